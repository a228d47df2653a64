// The dvl_velocity plugin as the host loads it (Boost.DLL), against the test kernel: parameters,
// calibration-variable registration, the update it hands the kernel (residual and Jacobian
// columns), invalid-sample handling, and calibration on a known trajectory.
#include <gtest/gtest.h>

#include <functional>

#include "analytic_motion.hpp"
#include "dvl_velocity_model.hpp"
#include "plugin_test_util.hpp"

namespace {

using dvio::Mat3;
using dvio::ParamValue;
using dvio::Quat;
using dvio::Vec3;
using dvio::test::AnalyticMotion;
using dvio::test::TestKernel;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

/// The test kernel's IMU readings taken from `m` (which must outlive the kernel's use of them).
std::function<dvio::ImuReading(double)> imuOf(const AnalyticMotion& m) {
  return [&m](double t) {
    const auto s = m.imu(t);
    return dvio::ImuReading{t, s.w, s.a};
  };
}

AnalyticMotion richMotion() {
  AnalyticMotion m;
  m.R0 = dvio::rotationFromRpy(0.05, -0.03, 0.4);
  m.yaw = {0.6, 0.35, 0.0};
  m.pitch = {0.15, 0.8, 0.3};
  m.roll = {0.2, 1.1, 0.7};
  m.vel = Vec3(0.3, 0.0, 0.0);
  m.px = {1.5, 0.4, 0.0};
  m.py = {1.0, 0.3, 1.0};
  m.pz = {0.3, 0.5, 0.2};
  m.bg = Vec3(0.001, -0.002, 0.0005);
  m.ba = Vec3(0.01, -0.02, 0.005);
  return m;
}

void configureMeta(TestKernel& k) {
  auto& meta = k.mutableMeta();
  meta.imu_T_dvl.q = Quat(dvio::rotationFromRpy(0.0, 0.0, 45.0 * kDeg));
  meta.imu_T_dvl.p = Vec3(0.15, 0.0, 0.20);
  meta.time_offset_dvl = 0.2;
}

void holdTruth(TestKernel& k, const AnalyticMotion& m, double t) {
  const auto s = m.at(t);
  k.setImuState(t, Quat(s.R), s.p, s.v, m.bg, m.ba);
}

dvio::DvlVelocity sampleAt(const AnalyticMotion& m, const Mat3& R_DtoI, const Vec3& p_ID, double t_true,
                           double t_stamp, double scale = 1.0) {
  const auto s = m.at(t_true);
  const Vec3 v = scale * R_DtoI.transpose() * (s.R.transpose() * s.v + s.w.cross(p_ID));
  return dvio::DvlVelocity(t_stamp, v, true);
}

TEST(DvlVelocityPlugin, DeclaresItsRoleAndParameters) {
  auto lp = dvio::test::loadPlugin("dvl_velocity");
  const auto info = lp.plugin->info();
  EXPECT_EQ(info.name, "dvl_velocity");
  ASSERT_EQ(info.roles.size(), 1u);
  EXPECT_EQ(info.roles[0], dvio::Role::SensorUpdate);
  dvio::ParamSchema s;
  lp.plugin->declare(s);
  const auto* sigma = s.find("sigma");
  ASSERT_NE(sigma, nullptr);
  // Empty: the recording's own figure (meta.yaml noise.dvl_velocity_sigma), issue 23.
  EXPECT_TRUE(std::get<std::vector<double>>(*sigma->default_value).empty());
  EXPECT_EQ(sigma->unit, "m/s");
  for (const char* k : {"estimate_rotation", "estimate_translation", "estimate_scale", "estimate_time_offset",
                        "sigma_rotation", "sigma_translation", "sigma_scale", "sigma_time_offset", "R_DtoI", "p_ID"})
    EXPECT_NE(s.find(k), nullptr) << k;
  for (const auto& spec : s.specs()) EXPECT_FALSE(spec.doc.empty()) << spec.name;
}

TEST(DvlVelocityPlugin, RegistersTheCalibrationVariablesItIsAskedToEstimate) {
  auto lp = dvio::test::loadPlugin("dvl_velocity");
  TestKernel k;
  configureMeta(k);
  lp.plugin->setInstanceName("dvl_aft");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "dvl_aft",
                                              {{"estimate_rotation", true},
                                               {"estimate_scale", true},
                                               {"estimate_time_offset", true},
                                               {"sigma_time_offset", 0.3},
                                               {"sigma_scale", 0.04}}),
                       k);
  EXPECT_EQ(k.subscriptions, (std::vector<std::string>{"dvl"}));
  EXPECT_EQ(k.registered, (std::vector<std::string>{"dvl_aft.R_DtoI", "dvl_aft.scale", "dvl_aft.t_d"}));
  const auto& P = k.state().covariance();
  const auto td = k.state().calibrationVar("dvl_aft.t_d");
  const auto sc = k.state().calibrationVar("dvl_aft.scale");
  const auto rot = std::dynamic_pointer_cast<const dvio::RotationVar>(k.state().calibrationVar("dvl_aft.R_DtoI"));
  ASSERT_TRUE(td && sc && rot);
  EXPECT_DOUBLE_EQ(P(td->index(), td->index()), 0.09);
  EXPECT_DOUBLE_EQ(P(sc->index(), sc->index()), 0.0016);
  EXPECT_DOUBLE_EQ(P(rot->index(), rot->index()), 0.02 * 0.02);
  EXPECT_NEAR(td->valueVector()(0), 0.2, 1e-15);  // meta.yaml time_offset_dvl
  EXPECT_LT((rot->R() - k.meta().imu_T_dvl.R()).norm(), 1e-12);
  // t_IMU = t_DVL + t_d.
  EXPECT_DOUBLE_EQ(lp.plugin->processingTime(dvio::DvlVelocity(10.0, Vec3::Zero(), true)), 10.2);
}

TEST(DvlVelocityPlugin, ConfigOverridesMetaAndRejectsBadValues) {
  {
    auto lp = dvio::test::loadPlugin("dvl_velocity");
    TestKernel k;
    configureMeta(k);
    lp.plugin->setInstanceName("dvl_velocity");
    lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "dvl_velocity", {{"time_offset", -0.1}}), k);
    EXPECT_TRUE(k.registered.empty());
    EXPECT_DOUBLE_EQ(lp.plugin->processingTime(dvio::DvlVelocity(10.0, Vec3::Zero(), true)), 9.9);
  }
  // One sentence: "key 'plugins.dvl_velocity.NAME' PROBLEM." (file:line first when read from a file).
  auto expectError = [](const std::map<std::string, ParamValue>& over, const std::string& key,
                        const std::string& problem) {
    auto lp = dvio::test::loadPlugin("dvl_velocity");
    TestKernel k;
    lp.plugin->setInstanceName("dvl_velocity");
    try {
      lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "dvl_velocity", over), k);
      ADD_FAILURE() << "no error for " << key;
    } catch (const dvio::InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("key 'plugins.dvl_velocity." + key + "' ", 0), 0u) << what;
      EXPECT_NE(what.find(problem), std::string::npos) << what;
      EXPECT_EQ(what.back(), '.') << what;
    }
  };
  expectError({{"sigma", std::vector<double>{0.05, -0.05, 0.05}}}, "sigma", "positive numbers only (found -0.05)");
  expectError({{"R_DtoI", std::vector<double>{0.0, 0.0, 1.0}}}, "R_DtoI", "needs 4 numbers (quaternion x, y, z, w)");
  expectError({{"R_DtoI", std::vector<double>{0.0, 0.0, 0.0, 0.0}}}, "R_DtoI", "zero norm");
  expectError({{"p_ID", std::vector<double>{0.1}}}, "p_ID", "needs 3 numbers (x, y, z in m)");
  expectError({{"scale", -1.0}}, "scale", "must be a positive number (got -1)");
  expectError({{"max_speed", 0.0}}, "max_speed", "must be a positive number (got 0)");
  expectError({{"late_tolerance", -0.1}}, "late_tolerance", "must be zero or positive (got -0.1)");
  expectError({{"estimate_scale", true}, {"sigma_scale", 0.0}}, "sigma_scale", "must be a positive number");
}

/// At the true state the residual vanishes, and the Jacobian columns the plugin hands the kernel
/// are the model's blocks in the order of the variables it names.
/// The model's input at the truth of motion m at time t, for the kernel's DVL extrinsic.
dvio::dvl::DvlModelInput truthInput(const AnalyticMotion& m, const TestKernel& k, double t) {
  const auto s = m.at(t);
  dvio::dvl::DvlModelInput in;
  in.R_ItoG = s.R;
  in.v_G = s.v;
  in.w_m = m.imu(t).w;
  in.bg = m.bg;
  in.R_DtoI = k.meta().imu_T_dvl.R();
  in.p_ID = k.meta().imu_T_dvl.p;
  in.a_m = m.imu(t).a;
  in.ba = m.ba;
  in.alpha = s.alpha;
  return in;
}

TEST(DvlVelocityPlugin, UpdateAtTheTruthHasZeroResidualAndTheModelJacobian) {
  auto lp = dvio::test::loadPlugin("dvl_velocity");
  TestKernel k;
  configureMeta(k);
  // Velocity along every body axis and brisk rotations, so that the rotation about each axis and
  // the lever arm (through ω × p_ID) are all seen.
  AnalyticMotion m = richMotion();
  m.py = {1.5, 0.35, 1.0};
  m.pz = {0.8, 0.3, 0.2};
  m.roll = {0.4, 1.1, 0.7};
  k.setImuFunction(imuOf(m));
  lp.plugin->setInstanceName("dvl_velocity");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "dvl_velocity",
                                              {{"estimate_rotation", true},
                                               {"estimate_translation", true},
                                               {"estimate_scale", true},
                                               {"estimate_time_offset", true},
                                               {"angular_accel_window", 0.02}}),
                       k);
  const double t_stamp = 12.3, t = t_stamp + 0.2;
  holdTruth(k, m, t);
  const Mat3 R_DtoI = k.meta().imu_T_dvl.R();
  const Vec3 p_ID = k.meta().imu_T_dvl.p;
  lp.plugin->onMeasurement(sampleAt(m, R_DtoI, p_ID, t, t_stamp), k);
  ASSERT_EQ(k.updates, 1);
  EXPECT_LT(k.lastUpdate().r.norm(), 1e-12);
  ASSERT_EQ(k.lastUpdate().variables.size(), 7u);
  const char* names[] = {"imu.q", "imu.v", "imu.bg", "dvl_velocity.R_DtoI", "dvl_velocity.p_ID", "dvl_velocity.scale",
                         "dvl_velocity.t_d"};
  for (size_t i = 0; i < 7; ++i) EXPECT_EQ(k.lastUpdate().variables[i]->name(), names[i]);
  ASSERT_EQ(k.lastUpdate().H.rows(), 3);
  ASSERT_EQ(k.lastUpdate().H.cols(), 17);
  const auto out = dvio::dvl::evaluateDvl(truthInput(m, k, t));
  EXPECT_LT((k.lastUpdate().H.block<3, 3>(0, 0) - out.H_theta).norm(), 1e-12);
  EXPECT_LT((k.lastUpdate().H.block<3, 3>(0, 3) - out.H_v).norm(), 1e-12);
  EXPECT_LT((k.lastUpdate().H.block<3, 3>(0, 6) - out.H_bg).norm(), 1e-12);
  EXPECT_LT((k.lastUpdate().H.block<3, 3>(0, 9) - out.H_R_DtoI).norm(), 1e-12);
  EXPECT_LT((k.lastUpdate().H.block<3, 3>(0, 12) - out.H_p_ID).norm(), 1e-12);
  EXPECT_LT((k.lastUpdate().H.col(15) - out.H_scale).norm(), 1e-12);
  // ω̇ from the gyro difference over 0.02 s: close to, not equal to, the analytic one.
  EXPECT_LT((k.lastUpdate().H.col(16) - out.H_td).norm(), 1e-3 * out.H_td.norm());
  EXPECT_NEAR(k.lastUpdate().R(0, 0), 0.05 * 0.05, 1e-15);
}

/// While t_d is estimated, a sample whose validity time fell a little behind the filter (t_d was
/// just corrected downwards) is processed at the filter's time with its prediction carried back by
/// dh/dt, instead of being dropped.
TEST(DvlVelocityPlugin, SlightlyLateSampleIsCarriedBackToItsValidityTime) {
  auto lp = dvio::test::loadPlugin("dvl_velocity");
  TestKernel k;
  configureMeta(k);
  k.mutableMeta().time_offset_dvl = 0.0;
  const AnalyticMotion m = richMotion();
  k.setImuFunction(imuOf(m));
  lp.plugin->setInstanceName("dvl_velocity");
  lp.plugin->configure(
      dvio::test::makeParams(*lp.plugin, "dvl_velocity", {{"estimate_time_offset", true}, {"late_tolerance", 0.3}}), k);
  holdTruth(k, m, 20.1);
  const Mat3 R_DtoI = k.meta().imu_T_dvl.R();
  const Vec3 p_ID = k.meta().imu_T_dvl.p;
  const dvio::DvlVelocity late = sampleAt(m, R_DtoI, p_ID, 20.0, 20.0);
  EXPECT_DOUBLE_EQ(lp.plugin->processingTime(late), 20.1);                                       // 0.1 s late: now
  EXPECT_DOUBLE_EQ(lp.plugin->processingTime(sampleAt(m, R_DtoI, p_ID, 19.7, 19.7)), 19.7);     // too late: dropped
  EXPECT_DOUBLE_EQ(lp.plugin->processingTime(sampleAt(m, R_DtoI, p_ID, 20.5, 20.5)), 20.5);     // future: as is
  lp.plugin->onMeasurement(late, k);
  ASSERT_EQ(k.updates, 1);
  // Without the correction the residual would be h(20.0) - h(20.1).
  const Vec3 uncorrected = late.v - sampleAt(m, R_DtoI, p_ID, 20.1, 20.1).v;
  EXPECT_GT(uncorrected.norm(), 5e-3);
  EXPECT_LT(k.lastUpdate().r.norm(), 0.05 * uncorrected.norm());
}

TEST(DvlVelocityPlugin, InvalidSamplesAreSkippedCountedAndTheSilenceIsLogged) {
  auto lp = dvio::test::loadPlugin("dvl_velocity");
  TestKernel k;
  const AnalyticMotion m = richMotion();
  lp.plugin->setInstanceName("dvl_velocity");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "dvl_velocity", {}), k);
  const double nan = std::nan("");
  double t = 0.0;
  auto feed = [&](const Vec3& v, bool valid) {
    holdTruth(k, m, t);
    lp.plugin->onMeasurement(dvio::DvlVelocity(t, v, valid), k);
    t += 0.25;
  };
  feed(Vec3(0.1, 0.0, 0.0), true);
  feed(Vec3(0.1, 0.0, 0.0), false);                 // flagged
  feed(Vec3(nan, 0.0, 0.0), true);                  // non-finite
  feed(Vec3(-32.768, -32.768, -32.768), true);      // sentinel
  for (int i = 0; i < 8; ++i) feed(Vec3(0.1, 0.0, 0.0), false);  // 2 s without lock
  EXPECT_EQ(k.updates, 1);
  EXPECT_TRUE(k.logger_.contains("DVL went silent at t = 0.000 s"));
  feed(Vec3(0.1, 0.0, 0.0), true);
  EXPECT_EQ(k.updates, 2);
  EXPECT_TRUE(k.logger_.contains("DVL back at t = 3.000 s"));
  lp.plugin->finish(k);
  EXPECT_EQ(k.reports.at("dvl_velocity.invalid"), 11.0);
  EXPECT_EQ(k.reports.at("dvl_velocity.received"), 13.0);
  EXPECT_EQ(k.reports.at("dvl_velocity.silent_gaps"), 1.0);
  EXPECT_NEAR(k.reports.at("dvl_velocity.longest_gap_s"), 3.0, 1e-12);
}

/// With the vehicle's trajectory known, the plugin's EKF updates (through the test kernel)
/// recover an injected 0.5 s DVL delay and a 5% scale error: the calibration path of issue 4 in
/// isolation from propagation.
TEST(DvlVelocityPlugin, EstimatesTimeOffsetAndScaleOnAKnownTrajectory) {
  auto lp = dvio::test::loadPlugin("dvl_velocity");
  TestKernel k;
  configureMeta(k);
  k.mutableMeta().time_offset_dvl = 0.0;
  const AnalyticMotion m = richMotion();
  k.setImuFunction(imuOf(m));
  lp.plugin->setInstanceName("dvl_velocity");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "dvl_velocity",
                                              {{"estimate_scale", true},
                                               {"estimate_time_offset", true},
                                               {"sigma_time_offset", 1.0},
                                               {"sigma_scale", 0.1}}),
                       k);
  const double td_true = 0.5, s_true = 1.05;
  dvio::test::NoiseGen noise(9);
  const Mat3 R_DtoI = k.meta().imu_T_dvl.R();
  const Vec3 p_ID = k.meta().imu_T_dvl.p;
  for (double stamp = 1.0; stamp < 121.0; stamp += 0.25) {
    dvio::DvlVelocity d = sampleAt(m, R_DtoI, p_ID, stamp + td_true, stamp, s_true);
    d.v += noise.vec(0.05);
    holdTruth(k, m, lp.plugin->processingTime(d));
    lp.plugin->onMeasurement(d, k);
  }
  const auto td = k.state().calibrationVar("dvl_velocity.t_d");
  const auto sc = k.state().calibrationVar("dvl_velocity.scale");
  EXPECT_NEAR(td->valueVector()(0), td_true, 0.02);
  EXPECT_NEAR(sc->valueVector()(0), s_true, 0.005);
  // The reported uncertainty covers the error.
  const auto& P = k.state().covariance();
  EXPECT_LT(std::abs(td->valueVector()(0) - td_true), 3.0 * std::sqrt(P(td->index(), td->index())) + 1e-3);
}

TEST(DvlVelocityPlugin, EstimatesTheExtrinsicRotationAndLeverArmOnAKnownTrajectory) {
  auto lp = dvio::test::loadPlugin("dvl_velocity");
  TestKernel k;
  configureMeta(k);
  k.mutableMeta().time_offset_dvl = 0.0;
  const Mat3 R_true = k.meta().imu_T_dvl.R();
  const Vec3 p_true = k.meta().imu_T_dvl.p;
  // The filter starts from a 2-degree, 5-cm-wrong extrinsic.
  k.mutableMeta().imu_T_dvl.q = Quat(R_true * dvio::expSO3(Vec3(1.0, -1.0, 1.0).normalized() * 2.0 * kDeg));
  k.mutableMeta().imu_T_dvl.p = p_true + Vec3(0.03, -0.03, 0.03);
  // Velocity along every body axis and brisk rotations, so that the rotation about each axis and
  // the lever arm (through ω × p_ID) are all seen.
  AnalyticMotion m = richMotion();
  m.py = {1.5, 0.35, 1.0};
  m.pz = {0.8, 0.3, 0.2};
  m.roll = {0.4, 1.1, 0.7};
  k.setImuFunction(imuOf(m));
  lp.plugin->setInstanceName("dvl_velocity");
  lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "dvl_velocity",
                                              {{"estimate_rotation", true},
                                               {"estimate_translation", true},
                                               {"sigma_rotation", 0.05},
                                               {"sigma_translation", 0.1}}),
                       k);
  dvio::test::NoiseGen noise(10);
  for (double t = 1.0; t < 121.0; t += 0.25) {
    dvio::DvlVelocity d = sampleAt(m, R_true, p_true, t, t);
    d.v += noise.vec(0.02);
    holdTruth(k, m, t);
    lp.plugin->onMeasurement(d, k);
  }
  const auto rot = std::dynamic_pointer_cast<const dvio::RotationVar>(k.state().calibrationVar("dvl_velocity.R_DtoI"));
  const auto tr = std::dynamic_pointer_cast<const dvio::Vec3Var>(k.state().calibrationVar("dvl_velocity.p_ID"));
  const auto& P = k.state().covariance();
  EXPECT_LT(dvio::logSO3(rot->R().transpose() * R_true).norm(), 0.2 * kDeg)
      << dvio::logSO3(rot->R().transpose() * R_true).transpose() << " sigma "
      << P.diagonal().segment<3>(rot->index()).cwiseSqrt().transpose();
  EXPECT_LT((tr->value() - p_true).norm(), 0.01) << (tr->value() - p_true).transpose() << " sigma "
      << P.diagonal().segment<3>(tr->index()).cwiseSqrt().transpose();
}

}  // namespace

namespace {

// The plugin's whole Jacobian, every block it binds (IMU attitude, velocity, gyro bias, the four
// calibration variables), against the SDK's numeric Jacobian through each variable's own boxplus.
TEST(DvlVelocityPlugin, JacobianOfTheUpdateMatchesTheSdksNumericJacobian) {
  auto lp = dvio::test::loadPlugin("dvl_velocity");
  TestKernel k;
  configureMeta(k);
  AnalyticMotion m = richMotion();
  k.setImuFunction(imuOf(m));
  k.configure(*lp.plugin, "dvl_velocity",
              {{"estimate_rotation", true},
               {"estimate_translation", true},
               {"estimate_scale", true},
               {"estimate_time_offset", true},
               {"angular_accel_window", 0.0}});
  const double t_stamp = 7.7, t = t_stamp + 0.2;
  holdTruth(k, m, t);
  const dvio::DvlVelocity d = sampleAt(m, k.meta().imu_T_dvl.R(), k.meta().imu_T_dvl.p, t + 0.03, t_stamp);
  const auto c = dvio::testing::checkPluginJacobian(k, *lp.plugin, d);
  EXPECT_LT(c.max_relative_error, 1e-6) << c.report;
  EXPECT_EQ(k.lastUpdate().variables.size(), 7u);
}

}  // namespace

/// Issue 23: the DVL's noise is the recording's (meta.yaml noise.dvl_velocity_sigma) unless the config
/// sets it, and with the DVL's period known its ping-interval average adds dh/dt dh/dtᵀ · T²/12.
TEST(DvlVelocityPlugin, NoiseComesFromTheRecordingAndCarriesItsPingAverage) {
  AnalyticMotion m = richMotion();
  for (const bool period_known : {false, true}) {
    auto lp = dvio::test::loadPlugin("dvl_velocity");
    TestKernel k;
    configureMeta(k);
    k.mutableMeta().dvl_velocity_sigma = 0.02;
    k.mutableMeta().dvl_rate = 1.0;
    if (period_known) k.mutableMeta().given["rates.dvl"] = "meta.yaml:4";
    k.setImuFunction(imuOf(m));
    lp.plugin->setInstanceName("dvl_velocity");
    lp.plugin->configure(dvio::test::makeParams(*lp.plugin, "dvl_velocity"), k);
    const double t_stamp = 12.3, t = t_stamp + 0.2;
    holdTruth(k, m, t);
    lp.plugin->onMeasurement(sampleAt(m, k.meta().imu_T_dvl.R(), k.meta().imu_T_dvl.p, t, t_stamp), k);
    ASSERT_EQ(k.updates, 1);
    Eigen::Matrix3d expected = Eigen::Matrix3d::Identity() * 0.02 * 0.02;
    if (period_known) {
      // alpha is not used without an estimated t_d: the plugin's H_td has no lever-arm term then.
      dvio::dvl::DvlModelInput in = truthInput(m, k, t);
      in.alpha = Vec3::Zero();
      const auto out = dvio::dvl::evaluateDvl(in);
      expected += out.H_td * out.H_td.transpose() / 12.0;  // T = 1 s
      EXPECT_GT(out.H_td.norm(), 0.01);                     // the motion accelerates: the term is seen
    }
    EXPECT_LT((k.lastUpdate().R - expected).norm(), 1e-9) << "period known: " << period_known;
    bool said = false;
    for (const auto& l : k.setup_notes) said = said || l.find("sigma = [0.020, 0.020, 0.020] m/s") != std::string::npos;
    EXPECT_TRUE(said);
  }
}
