// The pressure plugin as the host loads it, against the test kernel: reference pressure from the
// initializer or the first samples, residuals against hydrostatics, the Jacobian columns (with the
// DVL extrinsics when the DVL plugin estimates them), noise from meta.yaml, invalid samples.
#include <gtest/gtest.h>

#include "plugin_test_kernel.hpp"
#include "pressure_model.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;
using dvio::test::TestKernel;

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kRho = 1000.0, kG = 9.80733, kAtm = 101325.0;

void configureMeta(TestKernel& k) {
  auto& meta = k.mutableMeta();
  meta.imu_T_dvl.q = Quat(dvio::rotationFromRpy(0.0, 0.0, 45.0 * kDeg));
  meta.imu_T_dvl.p = Vec3(0.15, 0.0, 0.20);
  meta.dvl_T_pressure.p = Vec3(0.0, 0.05, -0.05);
  meta.water_density = kRho;
  meta.gravity = kG;
  meta.pressure_sigma = 100.0;
  meta.time_offset_pressure = 0.05;
}

/// Absolute pressure at a sensor height z_P (G frame, z up) for a surface at z = 4 m.
double pressureAtHeight(double z_P) { return kAtm + kRho * kG * (4.0 - z_P); }

double sensorZ(const TestKernel& k, const Mat3& R, const Vec3& p) {
  return dvio::pressure::sensorHeight(R, p, k.meta().imu_T_dvl.R(), k.meta().imu_T_dvl.p, k.meta().dvl_T_pressure.p);
}

TEST(PressurePlugin, UsesTheInitializerReferenceAndPredictsHydrostaticHeights) {
  auto lp = dvio::test::loadPlugin("pressure");
  TestKernel k;
  configureMeta(k);
  lp.plugin->setInstanceName("pressure");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "pressure", {}), k);
  EXPECT_EQ(k.subscriptions, (std::vector<std::string>{"pressure"}));
  EXPECT_DOUBLE_EQ(lp.plugin->processingTime(dvio::PressureReading(3.0, 1e5)), 3.05);

  // Initial pose: tilted, at the origin; the reference was taken there.
  const Mat3 R0 = dvio::rotationFromRpy(8 * kDeg, -6 * kDeg, 0.0);
  dvio::InitialState init;
  init.t = 2.0;
  init.q_ItoG = Quat(R0);
  init.references["pressure_reference_pa"] = pressureAtHeight(sensorZ(k, R0, Vec3::Zero()));
  k.setInitialState(init);

  // Later: 1.3 m higher, rolled the other way (the lever arm moves the sensor differently).
  const Mat3 R1 = dvio::rotationFromRpy(-10 * kDeg, 4 * kDeg, 1.0);
  const Vec3 p1(5.0, -2.0, 1.3);
  k.setImuState(10.0, Quat(R1), p1, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  lp.plugin->onMeasurement(dvio::PressureReading(9.95, pressureAtHeight(sensorZ(k, R1, p1))), k);
  ASSERT_EQ(k.updates, 1);
  EXPECT_NEAR(k.last_r(0), 0.0, 1e-9);
  ASSERT_EQ(k.last_vars.size(), 2u);
  EXPECT_EQ(k.last_vars[0]->name(), "imu.q");
  EXPECT_EQ(k.last_vars[1]->name(), "imu.p");
  dvio::pressure::PressureModelInput in;
  in.R_ItoG = R1;
  in.p_I = p1;
  in.R_DtoI = k.meta().imu_T_dvl.R();
  in.p_ID = k.meta().imu_T_dvl.p;
  in.p_DP = k.meta().dvl_T_pressure.p;
  const auto out = dvio::pressure::evaluatePressure(in);
  ASSERT_EQ(k.last_H.cols(), 6);
  EXPECT_LT((k.last_H.block<1, 3>(0, 0) - out.H_theta).norm(), 1e-12);
  EXPECT_LT((k.last_H.block<1, 3>(0, 3) - out.H_p).norm(), 1e-12);
  // Noise: meta.yaml's 100 Pa as metres of water.
  EXPECT_NEAR(std::sqrt(k.last_R(0, 0)), 100.0 / (kRho * kG), 1e-12);

  // A 20 cm deeper reading gives a residual of -0.2 m.
  lp.plugin->onMeasurement(dvio::PressureReading(9.95, pressureAtHeight(sensorZ(k, R1, p1)) + kRho * kG * 0.2), k);
  EXPECT_NEAR(k.last_r(0), -0.2, 1e-9);
}

TEST(PressurePlugin, IncludesTheEstimatedDvlExtrinsicsWhenTheyExist) {
  auto lp = dvio::test::loadPlugin("pressure");
  TestKernel k;
  configureMeta(k);
  // What the dvl_velocity plugin registers when it estimates its extrinsics (a 2-degree error).
  const Mat3 R_est = k.meta().imu_T_dvl.R() * dvio::expSO3(Vec3(0.0, 2.0 * kDeg, 0.0));
  auto rot = std::make_shared<dvio::RotationVar>("dvl_velocity.R_DtoI", Quat(R_est));
  const Vec3 p_est(0.1, 0.02, 0.25);
  auto tr = std::make_shared<dvio::Vec3Var>("dvl_velocity.p_ID", p_est);
  k.registerVariable(rot, Eigen::MatrixXd::Identity(3, 3) * 1e-4);
  k.registerVariable(tr, Eigen::MatrixXd::Identity(3, 3) * 1e-4);
  lp.plugin->setInstanceName("pressure");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "pressure", {{"sigma", 0.02}}), k);
  dvio::InitialState init;
  init.references["pressure_reference_pa"] = 140000.0;
  k.setInitialState(init);
  const Mat3 R1 = dvio::rotationFromRpy(20 * kDeg, 10 * kDeg, 0.3);
  k.setImuState(5.0, Quat(R1), Vec3(1, 2, 0.5), Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  lp.plugin->onMeasurement(dvio::PressureReading(4.95, 140000.0 - kRho * kG * 0.5), k);
  ASSERT_EQ(k.last_vars.size(), 4u);
  EXPECT_EQ(k.last_vars[2], rot);
  EXPECT_EQ(k.last_vars[3], tr);
  dvio::pressure::PressureModelInput in;
  in.R_ItoG = R1;
  in.p_I = Vec3(1, 2, 0.5);
  in.R_DtoI = R_est;
  in.p_ID = p_est;  // (the variables themselves have moved with the update since)
  in.p_DP = k.meta().dvl_T_pressure.p;
  in.z_ref = dvio::pressure::sensorHeight(Mat3::Identity(), Vec3::Zero(), R_est, p_est, in.p_DP);
  const auto out = dvio::pressure::evaluatePressure(in);
  ASSERT_EQ(k.last_H.cols(), 12);
  EXPECT_LT((k.last_H.block<1, 3>(0, 6) - out.H_R_DtoI).norm(), 1e-12);
  EXPECT_LT((k.last_H.block<1, 3>(0, 9) - out.H_p_ID).norm(), 1e-12);
  EXPECT_GT(out.H_R_DtoI.norm(), 1e-3);
  // Residual = measured height change (0.5 m up) minus the predicted one.
  EXPECT_NEAR(k.last_r(0), 0.5 - out.h, 1e-9);
  EXPECT_NEAR(k.last_R(0, 0), 0.02 * 0.02, 1e-15);
}

TEST(PressurePlugin, WithoutAnInitializerReferenceTheFirstSamplesMakeIt) {
  auto lp = dvio::test::loadPlugin("pressure");
  TestKernel k;
  configureMeta(k);
  lp.plugin->setInstanceName("pressure");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "pressure", {{"reference_samples", std::int64_t{3}}}), k);
  k.setImuState(1.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  const double z0 = sensorZ(k, Mat3::Identity(), Vec3::Zero());
  for (double dp : {-30.0, 10.0, 20.0}) lp.plugin->onMeasurement(dvio::PressureReading(1.0, pressureAtHeight(z0) + dp), k);
  EXPECT_EQ(k.updates, 0);
  EXPECT_TRUE(k.logger_.contains("from the first 3 samples"));
  // Invalid readings are skipped and counted.
  lp.plugin->onMeasurement(dvio::PressureReading(1.5, std::nan("")), k);
  lp.plugin->onMeasurement(dvio::PressureReading(1.5, -5.0), k);
  EXPECT_EQ(k.updates, 0);
  k.setImuState(2.0, Quat::Identity(), Vec3(0, 0, -1.0), Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  lp.plugin->onMeasurement(dvio::PressureReading(2.0, pressureAtHeight(z0 - 1.0)), k);
  ASSERT_EQ(k.updates, 1);
  EXPECT_NEAR(k.last_r(0), 0.0, 1e-9);  // the mean of the three (0 Pa offset) is the reference
  lp.plugin->finish(k);
  EXPECT_EQ(k.reports.at("pressure.invalid"), 2.0);
  EXPECT_EQ(k.reports.at("pressure.accepted"), 1.0);
}

TEST(PressurePlugin, RejectsBadParameters) {
  // One sentence naming the key: "key 'plugins.pressure.NAME' PROBLEM."
  auto expectError = [](const std::map<std::string, dvio::ParamValue>& over, const std::string& key,
                        const std::string& problem) {
    auto lp = dvio::test::loadPlugin("pressure");
    TestKernel k;
    lp.plugin->setInstanceName("pressure");
    try {
      lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "pressure", over), k);
      ADD_FAILURE() << "no error for " << key;
    } catch (const dvio::InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("key 'plugins.pressure." + key + "' ", 0), 0u) << what;
      EXPECT_NE(what.find(problem), std::string::npos) << what;
    }
  };
  expectError({{"sigma", -1.0}}, "sigma", "or 0 to take meta.yaml's pressure_sigma");
  expectError({{"density", -1000.0}}, "density", "or 0 to take meta.yaml's water_density");
  expectError({{"gravity", -9.8}}, "gravity", "must be a positive number of m/s^2");
  expectError({{"p_DP", std::vector<double>{1.0}}}, "p_DP", "needs 3 numbers (x, y, z in m) or an empty list, but has 1");
  expectError({{"p_ID", std::vector<double>{1.0, 2.0, 3.0, 4.0}}}, "p_ID", "but has 4");
  expectError({{"R_DtoI", std::vector<double>{0.0, 0.0, 1.0}}}, "R_DtoI", "needs 4 numbers (quaternion x, y, z, w)");
  expectError({{"reference_samples", std::int64_t{0}}}, "reference_samples", "must be at least 1 (got 0)");
}

}  // namespace
