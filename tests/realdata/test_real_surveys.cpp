// Issue 23 on real data, with the shipped configs (no --set):
//  * the A-KIT Snapir survey (real fibre-optic IMU, 1 Hz DVL that lags the IMU by ~1 s, depth;
//    moving from the first sample): case 6 on each segment finishes within 1 % of distance (the
//    plain dead reckoning's 0.77 / 0.21 / 0.19 %, the data's README), no sensor rejected by the
//    gate more than 10 % of the time; a DVL clock shifted by +0.5 s and -0.8 s moves the offset
//    the alignment reports by that shift;
//  * the EuRoC fixture (a vibrating MEMS IMU) with a DVL and a pressure sensor synthesized from its
//    ground truth: no sensor rejected more than 10 %, depth RMSE <= 2 cm, position NEES <= 6;
//  * the kernel's gate recovery: a simulated run whose state is made wrong by an IMU shock recovers
//    (logged, counted) where the run without it does not, and --strict fails it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_fixture.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sources/sources.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "dvio/sim/synthetic_scheme.hpp"
#include "case_config.hpp"
#include "euroc_fixture.hpp"

namespace fs = std::filesystem;

namespace {

using dvio::Vec3;

// The runs open folders by path, through the source registry.
[[maybe_unused]] const bool kSourcesRegistered = (dvio::sources::registerRecordingSources(), true);

std::string akitDir(int seg) { return std::string(DVIO_SOURCE_DIR) + "/../shared/data/akit-snapir/seg" + std::to_string(seg); }
bool akitPresent() { return fs::is_regular_file(akitDir(1) + "/imu.csv"); }

using dvio::test::caseConfig;
using dvio::test::joined;

double yawOf(const dvio::Quat& q) {
  const dvio::Mat3 R = q.toRotationMatrix();
  return std::atan2(R(1, 0), R(0, 0));
}

dvio::StampedPose interpolate(const std::vector<dvio::StampedPose>& gt, double t) {
  auto it = std::lower_bound(gt.begin(), gt.end(), t, [](const dvio::StampedPose& p, double x) { return p.t < x; });
  if (it == gt.begin()) return gt.front();
  if (it == gt.end()) return gt.back();
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double s = (t - a.t) / (b.t - a.t);
  dvio::StampedPose p;
  p.t = t;
  p.p = (1 - s) * a.p + s * b.p;
  p.q = a.q.slerp(s, b.q);
  return p;
}

/// Horizontal error at time t (the estimate placed on the reference by its first pose, as below).
double horizontalErrorAt(const std::vector<dvio::StampedPose>& est, const std::vector<dvio::StampedPose>& gt, double t) {
  const dvio::StampedPose& e0 = est.front();
  const dvio::StampedPose g0 = interpolate(gt, e0.t);
  const double dyaw = yawOf(g0.q) - yawOf(e0.q);
  const dvio::Mat3 Rz = Eigen::AngleAxisd(dyaw, Vec3::UnitZ()).toRotationMatrix();
  const dvio::StampedPose e = interpolate(est, t);
  return (g0.p + Rz * (e.p - e0.p) - interpolate(gt, t).p).head<2>().norm();
}

/// The dead-reckoning baseline's figure for an estimate: the estimate placed on the reference by
/// its first pose's position and heading (the filter's frame is fixed that way at
/// initialization), then the horizontal error at its last pose over the reference's horizontal
/// path length between the two.
struct FinalError {
  double error = 0.0, distance = 0.0, depth_rmse = 0.0;
  double percent() const { return 100.0 * error / distance; }
};
FinalError finalHorizontalError(const std::vector<dvio::StampedPose>& est, const std::vector<dvio::StampedPose>& gt) {
  FinalError f;
  const dvio::StampedPose& e0 = est.front();
  const dvio::StampedPose g0 = interpolate(gt, e0.t);
  const double dyaw = yawOf(g0.q) - yawOf(e0.q);
  const dvio::Mat3 Rz = Eigen::AngleAxisd(dyaw, Vec3::UnitZ()).toRotationMatrix();
  auto placed = [&](const dvio::StampedPose& e) { return Vec3(g0.p + Rz * (e.p - e0.p)); };
  const double t_end = std::min(est.back().t, gt.back().t);
  const dvio::StampedPose* last = &est.front();
  double sq = 0.0;
  int n = 0;
  for (const auto& e : est) {
    if (e.t > t_end) break;
    last = &e;
    const double dz = placed(e).z() - interpolate(gt, e.t).p.z();
    sq += dz * dz;
    ++n;
  }
  f.depth_rmse = std::sqrt(sq / std::max(n, 1));
  f.error = (placed(*last) - interpolate(gt, last->t).p).head<2>().norm();
  const dvio::StampedPose* prev = nullptr;
  for (const auto& g : gt) {
    if (g.t < e0.t || g.t > last->t) continue;
    if (prev) f.distance += (g.p - prev->p).head<2>().norm();
    prev = &g;
  }
  return f;
}

/// The plain dead reckoning every real-data figure is compared with (no filter): the reference's
/// attitude at the first IMU sample, then the gyro integrated (no bias), the DVL's body-frame
/// velocity (identity extrinsic) held between samples and rotated by the current attitude,
/// integrated; depth from the reference is not used.
std::vector<std::pair<double, Vec3>> dvlOf(const dvio::Dataset& ds) {
  std::vector<std::pair<double, Vec3>> out;
  const auto it = ds.streams.find(dvio::mtype::kDvl);
  if (it == ds.streams.end()) return out;
  for (const auto& m : it->second)
    if (const auto* d = dynamic_cast<const dvio::DvlVelocity*>(m.get()); d && d->valid) out.emplace_back(d->t, d->v);
  return out;
}

std::vector<dvio::StampedPose> deadReckoning(const std::vector<dvio::ImuSample>& imu,
                                             const std::vector<std::pair<double, Vec3>>& dvl,
                                             const std::vector<dvio::StampedPose>& gt, double t_start) {
  std::vector<dvio::StampedPose> out;
  std::size_t i = 0, j = 0;
  while (i < imu.size() && imu[i].t < t_start) ++i;
  if (i + 1 >= imu.size()) return out;
  dvio::StampedPose x = interpolate(gt, imu[i].t);
  Vec3 v_body = Vec3::Zero();
  for (; i + 1 < imu.size(); ++i) {
    while (j < dvl.size() && dvl[j].first <= imu[i].t) v_body = dvl[j++].second;
    const double dt = imu[i + 1].t - imu[i].t;
    x.p += x.q.toRotationMatrix() * v_body * dt;
    x.q = (x.q * dvio::Quat(dvio::expSO3(0.5 * (imu[i].w + imu[i + 1].w) * dt))).normalized();
    x.t = imu[i + 1].t;
    if (out.empty() || x.t - out.back().t >= 0.1) out.push_back(x);
  }
  return out;
}

struct RunOutcome {
  dvio::RunSummary sum;
  std::vector<std::string> log;
};
RunOutcome runFolder(const std::string& config, const std::string& folder, std::vector<std::string> sets = {}) {
  dvio::StderrLogger log(dvio::LogLevel::Off);
  dvio::Estimator est(caseConfig(config, std::move(sets)), log);
  est.open(folder);
  RunOutcome r{est.run(), {}};
  r.log = log.history();
  return r;
}

double reported(const dvio::RunSummary& s, const std::string& key) {
  const auto it = s.report.find(key);
  return it == s.report.end() ? std::nan("") : it->second;
}

void expectNoSensorRejectedOften(const dvio::RunSummary& s, const std::string& what) {
  for (const auto& [who, u] : s.updates)
    EXPECT_LE(u.rejectionRate(), 0.10) << what << ": " << who << " rejected " << u.rejected << " of " << u.total();
}

TEST(AkitSurvey, CaseSixFinishesEverySegmentWithinOnePercentOfDistance) {
  if (!akitPresent()) GTEST_SKIP() << "A-KIT survey not found at " << akitDir(1);
  for (int seg = 1; seg <= 3; ++seg) {
    const RunOutcome r = runFolder("case06", akitDir(seg));
    ASSERT_TRUE(r.sum.ok) << "seg" << seg << ": " << r.sum.failure << "\n" << joined(r.log);
    EXPECT_EQ(r.sum.init_method, "dvl-aided");
    const auto gt = dvio::readTum(akitDir(seg) + "/groundtruth.tum");
    const FinalError f = finalHorizontalError(r.sum.trajectory, gt);
    const dvio::Dataset ds = dvio::openDataset(akitDir(seg));
    const FinalError dr = finalHorizontalError(deadReckoning(ds.imu, dvlOf(ds), gt, r.sum.trajectory.front().t), gt);
    std::string rej;
    for (const auto& [who, u] : r.sum.updates) rej += " " + who + " " + std::to_string(100.0 * u.rejectionRate()) + " %";
    std::printf("seg%d: final horizontal error %.2f m of %.0f m (%.2f %%; dead reckoning from the same time %.2f m, "
                "%.2f %%), depth RMSE %.3f m, DVL time offset %.3f +- %.3f s, rejected:%s\n",
                seg, f.error, f.distance, f.percent(), dr.error, dr.percent(), f.depth_rmse,
                reported(r.sum, "init.dvl_time_offset_s"), reported(r.sum, "init.dvl_time_offset_sigma_s"), rej.c_str());
    EXPECT_LE(f.percent(), 1.0) << "seg" << seg;
    expectNoSensorRejectedOften(r.sum, "seg" + std::to_string(seg));
    // This DVL lags the IMU by about a second (the README): the search finds it.
    EXPECT_NEAR(reported(r.sum, "init.dvl_time_offset_s"), 1.0, 0.25) << "seg" << seg;
  }
}

/// Copies a segment with its DVL stamps moved by `shift` seconds (a DVL clock further off).
std::string shiftedCopy(int seg, double shift, const fs::path& dir) {
  fs::create_directories(dir);
  for (const char* f : {"imu.csv", "pressure.csv", "groundtruth.tum", "meta.yaml"})
    fs::copy_file(akitDir(seg) + "/" + f, dir / f, fs::copy_options::overwrite_existing);
  std::ifstream in(akitDir(seg) + "/dvl.csv");
  std::ofstream out(dir / "dvl.csv");
  std::string line;
  std::getline(in, line);
  out << line << "\n";
  while (std::getline(in, line)) {
    const auto c = line.find(',');
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6f", std::stod(line.substr(0, c)) + shift);
    out << buf << line.substr(c) << "\n";
  }
  return dir.string();
}

TEST(AkitSurvey, TheAlignmentFollowsAShiftedDvlClock) {
  if (!akitPresent()) GTEST_SKIP() << "A-KIT survey not found at " << akitDir(1);
  const int seg = 3;
  const RunOutcome base = runFolder("case06", akitDir(seg));
  ASSERT_TRUE(base.sum.ok) << base.sum.failure;
  const double td0 = reported(base.sum, "init.dvl_time_offset_s");
  const auto gt = dvio::readTum(akitDir(seg) + "/groundtruth.tum");
  for (double shift : {0.5, -0.8}) {
    const fs::path dir = fs::temp_directory_path() / ("dvio_akit_shift_" + std::to_string(::getpid()) + "_" +
                                                      std::to_string(static_cast<int>(shift * 10)));
    const RunOutcome r = runFolder("case06", shiftedCopy(seg, shift, dir));
    fs::remove_all(dir);
    ASSERT_TRUE(r.sum.ok) << "shift " << shift << ": " << r.sum.failure << "\n" << joined(r.log);
    // t_IMU = t_DVL + t_d: stamps later by `shift` need an offset smaller by `shift`.
    const double td = reported(r.sum, "init.dvl_time_offset_s");
    std::printf("DVL stamps shifted by %+.1f s: offset %.3f s (unshifted %.3f s)\n", shift, td, td0);
    EXPECT_NEAR(td - td0, -shift, 0.1) << "shift " << shift;
    const FinalError f = finalHorizontalError(r.sum.trajectory, gt);
    EXPECT_LE(f.percent(), 1.0) << "shift " << shift << ": " << f.error << " m of " << f.distance << " m";
  }
}

/// The EuRoC fixture with a DVL (identity extrinsic, 10 Hz, 0.02 m/s) and a pressure sensor (10 Hz,
/// 50 Pa, 5 m below the surface at the start) synthesized from its ground truth (central
/// differences of the 20 Hz positions, rotated into the IMU frame).
dvio::Dataset eurocWithDvlAndPressure() {
  dvio::Dataset ds = dvio::test::eurocFixtureDataset(false);
  const auto& gt = ds.groundtruth;
  std::mt19937 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  ds.meta.dvl_velocity_sigma = 0.02;
  ds.meta.pressure_sigma = 50.0;
  ds.meta.water_density = 1000.0;
  ds.meta.dvl_rate = 10.0;
  ds.meta.pressure_rate = 10.0;
  const double rho_g = ds.meta.water_density * ds.meta.gravity;
  auto& dvl = ds.streams[dvio::mtype::kDvl];
  auto& pr = ds.streams[dvio::mtype::kPressure];
  for (std::size_t k = 1; k + 1 < gt.size(); k += 2) {
    const Vec3 v_G = (gt[k + 1].p - gt[k - 1].p) / (gt[k + 1].t - gt[k - 1].t);
    const Vec3 v_I = gt[k].q.toRotationMatrix().transpose() * v_G;
    dvl.push_back(std::make_shared<dvio::DvlVelocity>(gt[k].t, Vec3(v_I + 0.02 * Vec3(n01(rng), n01(rng), n01(rng))), true));
    pr.push_back(std::make_shared<dvio::PressureReading>(
        gt[k].t, ds.meta.atmosphere_pa + rho_g * (5.0 - (gt[k].p.z() - gt.front().p.z())) + 50.0 * n01(rng)));
  }
  return ds;
}

TEST(EurocSynthetic, CaseSixWithADvlAndPressureFromTheGroundTruthIsConsistent) {
  if (!dvio::test::eurocFixturePresent()) GTEST_SKIP() << "EuRoC fixture not found at " << dvio::test::eurocFixtureDir();
  dvio::Dataset ds = eurocWithDvlAndPressure();
  const auto gt = ds.groundtruth;
  const auto dvl = dvlOf(ds);
  const auto imu = ds.imu;
  dvio::StderrLogger log(dvio::LogLevel::Off);
  dvio::Estimator est(caseConfig("case06"), log);
  est.open(std::move(ds));
  const dvio::RunSummary s = est.run();
  ASSERT_TRUE(s.ok) << s.failure << "\n" << joined(log.history());
  expectNoSensorRejectedOften(s, "EuRoC");
  const FinalError f = finalHorizontalError(s.trajectory, gt);
  dvio::eval::EvalOptions o;
  const dvio::eval::EvalResult e = dvio::eval::evaluate(gt, s.trajectory, o, &s.covariances);
  const FinalError dr = finalHorizontalError(deadReckoning(imu, dvl, gt, s.trajectory.front().t), gt);
  std::string rej;
  for (const auto& [who, u] : s.updates) rej += " " + who + " " + std::to_string(100.0 * u.rejectionRate()) + " %";
  std::printf("EuRoC + synthesized DVL/pressure: final horizontal error %.3f m of %.1f m (%.2f %%; dead reckoning %.3f m, "
              "%.2f %%), depth RMSE %.4f m (dead reckoning %.4f m), position NEES %.2f, orientation NEES %.2f, "
              "rejected:%s\n%s",
              f.error, f.distance, f.percent(), dr.error, dr.percent(), f.depth_rmse, dr.depth_rmse, e.nees.position,
              e.nees.orientation, rej.c_str(), joined(s.setup).c_str());
  EXPECT_LE(f.depth_rmse, 0.02);
  ASSERT_TRUE(e.has_nees);
  EXPECT_LE(e.nees.position, 6.0);
  // The vibration the standstill shows (about 40x the data sheet) is what the filter used.
  bool measured = false;
  for (const auto& l : s.setup) measured = measured || l.find("imu.accel_noise: configured") != std::string::npos;
  EXPECT_TRUE(measured) << joined(s.setup);
}

// ---- the gate recovery on a consistent simulated run

/// A shock at t0 + 60 s: 1.5 s of an extra 1.5 m/s^2 forward in the accelerometer (a bump the IMU
/// reads and the vehicle does not make).  The filter, trusting its IMU, ends 2 m/s off with a
/// velocity sigma of a few cm/s, and every DVL update after it disagrees with the state.
dvio::Dataset shockedRun() {
  dvio::sim::registerSyntheticScheme();
  dvio::Dataset ds = dvio::openDataset("synthetic:icewater?seed=3&duration=200&camera=none");
  const double t0 = ds.imu.front().t + 60.0;
  for (auto& s : ds.imu)
    if (s.t >= t0 && s.t < t0 + 1.5) s.a.x() += 1.5;
  return ds;
}

TEST(GateRecovery, TheKernelRecoversFromAWrongStateWhereTheRunWithoutItDoesNot) {
  const dvio::Dataset ds = shockedRun();
  const auto gt = ds.groundtruth;
  auto runWith = [&](std::vector<std::string> sets) {
    dvio::StderrLogger log(dvio::LogLevel::Off);
    dvio::Estimator est(caseConfig("case06", std::move(sets)), log);
    est.open(dvio::Dataset(ds));
    RunOutcome r{est.run(), {}};
    r.log = log.history();
    return r;
  };
  const RunOutcome off = runWith({"filter.recovery_time=0"});
  const RunOutcome on = runWith({});
  // What the position lost while the DVL was rejected stays lost (nothing here observes position);
  // what is checked is whether the error keeps growing after the recovery's time (the shock at
  // +60 s, 10 s of rejections): its largest growth beyond its value at +80 s.
  const double t0 = ds.imu.front().t, t_end = ds.imu.back().t - 1.0;
  auto growth = [&](const RunOutcome& r) {
    if (r.sum.trajectory.size() < 2 || r.sum.trajectory.back().t < t_end) return 1e9;
    const double e80 = horizontalErrorAt(r.sum.trajectory, gt, t0 + 80.0);
    double worst = 0.0;
    for (double t = t0 + 80.0; t <= t_end; t += 1.0)
      worst = std::max(worst, horizontalErrorAt(r.sum.trajectory, gt, t) - e80);
    return worst;
  };
  long off_rejected = 0;
  for (const auto& [who, u] : off.sum.updates) off_rejected += u.rejected;
  const double off_growth = growth(off);
  EXPECT_TRUE(!off.sum.ok || off_growth > 10.0) << "without recovery: ok " << off.sum.ok << ", growth " << off_growth;
  EXPECT_GT(off_rejected, 50);
  // With it: counted, logged, and the error stops growing.
  ASSERT_TRUE(on.sum.ok) << on.sum.failure << "\n" << joined(on.log);
  long recoveries = 0;
  for (const auto& [who, u] : on.sum.updates) recoveries += u.recoveries;
  EXPECT_GE(recoveries, 1);
  bool logged = false;
  for (const auto& l : on.log) logged = logged || l.find("gate recovery at t = ") != std::string::npos;
  EXPECT_TRUE(logged) << joined(on.log);
  const double on_growth = growth(on);
  std::printf("shocked run: recovered %ld times, error growth after +80 s %.2f m (without recovery: %s, growth %.2f m, "
              "%ld rejections)\n",
              recoveries, on_growth, off.sum.ok ? "ok" : off.sum.failure.c_str(), off_growth, off_rejected);
  EXPECT_LT(on_growth, 3.0);
}

class GateRecoveryCli : public dvio::test::CliTest {};

TEST_F(GateRecoveryCli, StrictFailsARunThatNeededARecovery) {
  const dvio::Dataset ds = shockedRun();
  dvio::writeDatasetDirectory(ds, path("shocked"));
  const auto lax = run("run " + std::string(DVIO_SOURCE_DIR) + "/configs/case06.yaml --data " + path("shocked") +
                       " --no-eval --out " + path("a.tum"));
  EXPECT_EQ(lax.code, 0) << lax.err;
  EXPECT_NE(lax.out.find("ok, with warnings"), std::string::npos) << lax.out;
  const auto strict = run("run " + std::string(DVIO_SOURCE_DIR) + "/configs/case06.yaml --data " + path("shocked") +
                          " --no-eval --strict --out " + path("b.tum"));
  EXPECT_EQ(strict.code, 1) << strict.out << strict.err;
}

}  // namespace
