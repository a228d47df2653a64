// The pressure plugin as the host loads it, against the test kernel: reference pressure from the
// initializer or the first samples, residuals against hydrostatics, the Jacobian columns (with the
// DVL extrinsics when the DVL plugin estimates them), noise from meta.yaml, invalid samples.
#include <gtest/gtest.h>

#include "plugin_test_util.hpp"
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
  lp.plugin->bind(k);  // the second phase of the life cycle (Plugin::bind)
  EXPECT_EQ(k.subscriptions, (std::vector<std::string>{"pressure"}));
  EXPECT_DOUBLE_EQ(lp.plugin->processingTime(dvio::PressureReading(3.0, 1e5)), 3.05);

  // Initial pose: tilted, at the origin; the reference was taken there.
  const Mat3 R0 = dvio::rotationFromRpy(8 * kDeg, -6 * kDeg, 0.0);
  dvio::InitialState init;
  init.t = 2.0;
  init.q_ItoG = Quat(R0);
  init.references["pressure_reference_pa"] = pressureAtHeight(sensorZ(k, R0, Vec3::Zero()));
  init.references["pressure_reference_samples"] = 4.0;  // the initializer's average of 4 samples
  k.setInitialState(init);

  // Later: 1.3 m higher, rolled the other way (the lever arm moves the sensor differently).
  const Mat3 R1 = dvio::rotationFromRpy(-10 * kDeg, 4 * kDeg, 1.0);
  const Vec3 p1(5.0, -2.0, 1.3);
  k.setImuState(10.0, Quat(R1), p1, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  lp.plugin->onMeasurement(dvio::PressureReading(9.95, pressureAtHeight(sensorZ(k, R1, p1))), k);
  ASSERT_EQ(k.updates, 1);
  EXPECT_NEAR(k.lastUpdate().r(0), 0.0, 1e-9);
  ASSERT_EQ(k.lastUpdate().variables.size(), 3u);
  EXPECT_EQ(k.lastUpdate().variables[0]->name(), "imu.q");
  EXPECT_EQ(k.lastUpdate().variables[1]->name(), "imu.p");
  // The reference's offset, estimated with the prior of an average of 4 samples, σ_b = σ/2; after
  // this one update (IMU position known to 1 µm) its variance is σ_b² σ² / (σ_b² + σ²) = σ²/5.
  const auto b = k.lastUpdate().variables[2];
  EXPECT_EQ(b->name(), "pressure.z_ref");
  EXPECT_NEAR(std::sqrt(k.state().covariance()(b->index(), b->index())), 100.0 / (kRho * kG) / std::sqrt(5.0), 1e-8);
  dvio::pressure::PressureModelInput in;
  in.R_ItoG = R1;
  in.p_I = p1;
  in.R_DtoI = k.meta().imu_T_dvl.R();
  in.p_ID = k.meta().imu_T_dvl.p;
  in.p_DP = k.meta().dvl_T_pressure.p;
  const auto out = dvio::pressure::evaluatePressure(in);
  ASSERT_EQ(k.lastUpdate().H.cols(), 7);
  EXPECT_LT((k.lastUpdate().H.block<1, 3>(0, 0) - out.H_theta).norm(), 1e-12);
  EXPECT_LT((k.lastUpdate().H.block<1, 3>(0, 3) - out.H_p).norm(), 1e-12);
  EXPECT_EQ(k.lastUpdate().H(0, 6), 1.0);
  // Noise: meta.yaml's 100 Pa as metres of water.
  EXPECT_NEAR(std::sqrt(k.lastUpdate().R(0, 0)), 100.0 / (kRho * kG), 1e-12);

  // A 20 cm deeper reading gives a residual of -0.2 m.
  lp.plugin->onMeasurement(dvio::PressureReading(9.95, pressureAtHeight(sensorZ(k, R1, p1)) + kRho * kG * 0.2), k);
  EXPECT_NEAR(k.lastUpdate().r(0), -0.2, 1e-9);
}

TEST(PressurePlugin, IncludesTheEstimatedDvlExtrinsicsWhenTheyExist) {
  // The DVL library first: it must outlive the pressure plugin and the kernel, which hold the
  // variables it created.
  auto dvl = dvio::test::loadPlugin("dvl_velocity");
  auto lp = dvio::test::loadPlugin("pressure");
  TestKernel k;
  configureMeta(k);
  // A DVL instance under a name of its own ("dvl_fwd", not "dvl_velocity") that estimates its
  // extrinsic, starting 2 degrees off meta.yaml's: pressure finds it by what it is (the extrinsic
  // of sensor frame "dvl"), not by the instance's name.
  const Mat3 R_est = k.meta().imu_T_dvl.R() * dvio::expSO3(Vec3(0.0, 2.0 * kDeg, 0.0));
  const Quat q_est(R_est);
  const Vec3 p_est(0.1, 0.02, 0.25);
  k.configure(*dvl.plugin, "dvl_fwd",
              {{"estimate_rotation", true},
               {"estimate_translation", true},
               {"sigma_rotation", 0.01},
               {"sigma_translation", 0.01},
               {"R_DtoI", std::vector<double>{q_est.x(), q_est.y(), q_est.z(), q_est.w()}},
               {"p_ID", std::vector<double>{p_est.x(), p_est.y(), p_est.z()}}});
  const auto rot = k.state().calibrationVar("dvl_fwd.R_DtoI");
  const auto tr = k.state().calibrationVar("dvl_fwd.p_ID");
  ASSERT_TRUE(rot && tr);
  EXPECT_EQ(k.calibration({dvio::CalibrationKind::ExtrinsicRotation, "dvl"}), rot);
  lp.plugin->setInstanceName("pressure");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "pressure", {{"sigma", 0.02}}), k);
  lp.plugin->bind(k);  // the second phase of the life cycle (Plugin::bind)
  dvio::InitialState init;
  init.references["pressure_reference_pa"] = 140000.0;
  k.setInitialState(init);
  const Mat3 R1 = dvio::rotationFromRpy(20 * kDeg, 10 * kDeg, 0.3);
  k.setImuState(5.0, Quat(R1), Vec3(1, 2, 0.5), Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  lp.plugin->onMeasurement(dvio::PressureReading(4.95, 140000.0 - kRho * kG * 0.5), k);
  ASSERT_EQ(k.lastUpdate().variables.size(), 5u);
  EXPECT_EQ(k.lastUpdate().variables[2], rot);
  EXPECT_EQ(k.lastUpdate().variables[3], tr);
  dvio::pressure::PressureModelInput in;
  in.R_ItoG = R1;
  in.p_I = Vec3(1, 2, 0.5);
  in.R_DtoI = R_est;
  in.p_ID = p_est;  // (the variables themselves have moved with the update since)
  in.p_DP = k.meta().dvl_T_pressure.p;
  in.z_ref = dvio::pressure::sensorHeight(Mat3::Identity(), Vec3::Zero(), R_est, p_est, in.p_DP);
  const auto out = dvio::pressure::evaluatePressure(in);
  ASSERT_EQ(k.lastUpdate().H.cols(), 13);
  EXPECT_LT((k.lastUpdate().H.block<1, 3>(0, 6) - out.H_R_DtoI).norm(), 1e-12);
  EXPECT_LT((k.lastUpdate().H.block<1, 3>(0, 9) - out.H_p_ID).norm(), 1e-12);
  EXPECT_GT(out.H_R_DtoI.norm(), 1e-3);
  // Residual = measured height change (0.5 m up) minus the predicted one.
  EXPECT_NEAR(k.lastUpdate().r(0), 0.5 - out.h, 1e-9);
  EXPECT_NEAR(k.lastUpdate().R(0, 0), 0.02 * 0.02, 1e-15);
  EXPECT_TRUE(k.logger_.contains("DVL frame 'dvl': rotation estimated by 'dvl_fwd', translation estimated by 'dvl_fwd'"));
}

TEST(PressurePlugin, TwoDvlsEstimatingOneFramesExtrinsicIsAConfigurationErrorNamingBoth) {
  auto a = dvio::test::loadPlugin("dvl_velocity");  // before the kernel: they outlive its state
  auto b = dvio::test::loadPlugin("dvl_velocity");
  auto c = dvio::test::loadPlugin("dvl_velocity");
  TestKernel k;
  configureMeta(k);
  k.configure(*a.plugin, "dvl_fwd", {{"estimate_rotation", true}});
  try {
    k.configure(*b.plugin, "dvl_aft", {{"estimate_rotation", true}});
    ADD_FAILURE() << "no error";
  } catch (const dvio::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("plugins 'dvl_fwd' and 'dvl_aft' both estimate the extrinsic rotation of sensor frame 'dvl'"),
              std::string::npos)
        << what;
  }
  // With a frame of its own the second DVL is fine, and a pressure sensor on the first finds it.
  k.configure(*c.plugin, "dvl_aft2", {{"estimate_rotation", true}, {"frame", std::string("dvl_aft")}});
  EXPECT_EQ(k.calibrationOwner({dvio::CalibrationKind::ExtrinsicRotation, "dvl"}), "dvl_fwd");
  EXPECT_EQ(k.calibrationOwner({dvio::CalibrationKind::ExtrinsicRotation, "dvl_aft"}), "dvl_aft2");
}

TEST(PressurePlugin, WithoutAnEstimatedExtrinsicItSaysItUsesTheFixedOne) {
  auto lp = dvio::test::loadPlugin("pressure");
  TestKernel k;
  configureMeta(k);
  lp.plugin->setInstanceName("pressure");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "pressure", {}), k);
  lp.plugin->bind(k);  // the second phase of the life cycle (Plugin::bind)
  dvio::InitialState init;
  init.references["pressure_reference_pa"] = 140000.0;
  k.setInitialState(init);
  lp.plugin->onMeasurement(dvio::PressureReading(0.0, 140000.0), k);
  EXPECT_TRUE(k.logger_.contains("DVL frame 'dvl': rotation fixed (config or meta.yaml imu_T_dvl"));
}

TEST(PressurePlugin, WithoutAnInitializerReferenceTheFirstSamplesMakeIt) {
  auto lp = dvio::test::loadPlugin("pressure");
  TestKernel k;
  configureMeta(k);
  lp.plugin->setInstanceName("pressure");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "pressure", {{"reference_samples", std::int64_t{3}}}), k);
  lp.plugin->bind(k);  // the second phase of the life cycle (Plugin::bind)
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
  EXPECT_NEAR(k.lastUpdate().r(0), 0.0, 1e-9);  // the mean of the three (0 Pa offset) is the reference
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

namespace {

// Every block the plugin binds (IMU attitude and position, the DVL extrinsic it takes from the DVL
// plugin) against the SDK's numeric Jacobian through each variable's own boxplus.
TEST(PressurePlugin, JacobianOfTheUpdateMatchesTheSdksNumericJacobian) {
  auto dvl = dvio::test::loadPlugin("dvl_velocity");  // outlives the pressure plugin and the kernel
  auto lp = dvio::test::loadPlugin("pressure");
  TestKernel k;
  configureMeta(k);
  k.configure(*dvl.plugin, "dvl_velocity", {{"estimate_rotation", true}, {"estimate_translation", true}});
  k.configure(*lp.plugin, "pressure", {});
  dvio::InitialState init;
  init.references["pressure_reference_pa"] = 140000.0;
  k.setInitialState(init);
  const Mat3 R1 = dvio::rotationFromRpy(25 * kDeg, -15 * kDeg, 0.8);
  k.setImuState(5.0, Quat(R1), Vec3(1, 2, -0.5), Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  const auto c = dvio::testing::checkPluginJacobian(k, *lp.plugin, dvio::PressureReading(4.95, 140000.0 + 3000.0));
  EXPECT_LT(c.max_relative_error, 1e-6) << c.report;
  EXPECT_EQ(k.lastUpdate().variables.size(), 5u);
}

}  // namespace

namespace {
/// A third-party plugin that registers the DVL frame's extrinsic rotation as a 3-vector: what
/// pressure reads as a rotation.  Before dvio 4.0 pressure's dynamic_pointer_cast silently took
/// the fixed value then.
class WrongTypeOwner final : public dvio::Plugin {
 public:
  dvio::PluginInfo info() const override { return {"wrong", "1", "registers a Vec3Var as a rotation", {}}; }
  void declare(dvio::ParamSchema&) const override {}
  void configure(const dvio::Params&, dvio::Kernel& k) override {
    k.registerCalibration(*this, {dvio::CalibrationKind::ExtrinsicRotation, "dvl"},
                          std::make_shared<dvio::Vec3Var>("wrong.R"), Eigen::Matrix3d::Identity() * 1e-4);
  }
};
}  // namespace

TEST(PressurePlugin, AnExtrinsicOfAnotherTypeIsAnErrorAtStartNamingBothPlugins) {
  auto lp = dvio::test::loadPlugin("pressure");
  TestKernel k;
  configureMeta(k);
  WrongTypeOwner owner;
  // Pressure first: bind() comes after every configure(), so the order does not matter.
  k.configureOnly(*lp.plugin, "pressure", {});
  k.configureOnly(owner, "odd_dvl", {});
  k.bind(owner);
  try {
    k.bind(*lp.plugin);
    ADD_FAILURE() << "no error";
  } catch (const dvio::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("plugin 'pressure' uses the extrinsic rotation of sensor frame 'dvl' as a RotationVar, but "
                        "plugin 'odd_dvl' registers it as a Vec3Var"),
              std::string::npos)
        << what;
  }
}
