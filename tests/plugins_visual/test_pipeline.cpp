// The plugin's per-frame pipeline (feature database -> clone policy -> triangulation -> refiners ->
// gated, compressed update -> marginalization) on a simulated upward camera under a rough ice
// plane, against the production filter core (dvio::testing::TestKernel) with a linear IMU stand-in
// (imu_stand_in.hpp).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <filesystem>
#include <optional>
#include <random>
#include <set>

#include "dvio/camera_frame.hpp"
#include "imu_stand_in.hpp"
#include "visual_msckf/visual_msckf.hpp"

using namespace dvio;
using namespace dvio::visual;
using dvio::visual::testing::defaultParams;
using FakeKernel = dvio::testing::TestKernel;

namespace {

/// Vehicle driving along x at 0.4 m/s under an ice surface about 1.6 m above, camera looking up.
struct Scenario {
  CameraModel cam;
  Extrinsic imu_T_cam;
  std::vector<Vec3> points;
  Vec3 rot_amp{0.03, 0.02, 0.1}, rot_freq{0.7, 0.4, 0.2};  // roll, pitch, yaw oscillations (rad, rad/s)
  double speed = 0.4;                                        // along x (m/s); the sway scales with it

  explicit Scenario(unsigned seed = 1) {
    cam.width = 808;
    cam.height = 620;
    cam.fx = 400;
    cam.fy = 390;
    cam.cx = 403.5;
    cam.cy = 309.5;
    imu_T_cam.q = Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
    imu_T_cam.p = Vec3(0.12, -0.03, 0.06);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(-3.0, 12.0), uy(-3.0, 3.0), dz(-0.05, 0.05);
    for (int i = 0; i < 1400; ++i) {
      const double x = ux(rng), y = uy(rng);
      points.emplace_back(x, y, 1.6 + 0.25 * std::sin(0.9 * x) * std::cos(0.6 * y) + dz(rng));
    }
  }
  StampedPose truth(double t) const {
    StampedPose s;
    s.t = t;
    s.p = Vec3(speed * t, 0.5 * speed * std::sin(0.3 * t), 0.125 * speed * std::sin(0.5 * t));
    s.q = Quat(rotationFromRpy(rot_amp.x() * std::sin(rot_freq.x() * t), rot_amp.y() * std::cos(rot_freq.y() * t),
                               rot_amp.z() * std::sin(rot_freq.z() * t)));
    return s;
  }
  Vec3 velocity(double t) const {
    return Vec3(speed, 0.15 * speed * std::cos(0.3 * t), 0.0625 * speed * std::cos(0.5 * t));
  }
  CameraPose cameraAt(double t) const {
    const StampedPose s = truth(t);
    return cameraPose(ClonePose{s.q.toRotationMatrix(), s.p}, CameraExtrinsic{imu_T_cam.R(), imu_T_cam.p});
  }
  /// Visible points with pixel noise σ (px).
  std::vector<FrameObservation> observe(double t, std::mt19937& rng, double sigma_px) const {
    std::normal_distribution<double> g(0.0, 1.0);
    const CameraPose c = cameraAt(t);
    std::vector<FrameObservation> obs;
    for (size_t i = 0; i < points.size(); ++i) {
      const Vec3 pc = c.R_CtoG.transpose() * (points[i] - c.p_CinG);
      if (pc.z() < 0.2) continue;
      const Eigen::Vector2d uv = pc.head<2>() / pc.z();
      const Eigen::Vector2d px = cam.project(uv);
      if (!cam.inImage(px, 10.0)) continue;
      FrameObservation o;
      o.id = static_cast<long>(i);
      // v before u: GCC's order for the former Vector2d(g(rng), g(rng)) (unspecified in C++), on every compiler.
      const double nv = g(rng), nu = g(rng);
      o.uv = uv + Eigen::Vector2d(sigma_px * nu / cam.fx, sigma_px * nv / cam.fy);
      obs.push_back(o);
    }
    return obs;
  }
};

/// Runs the plugin frame by frame.  In place of IMU propagation the estimate moves by the true
/// increment plus a random-walk error (σ per frame), with the matching covariance: a consistent,
/// linear stand-in, so that the visual update alone decides what happens to the errors.
struct Runner {
  Scenario sc;
  FakeKernel k;
  VisualMsckf plugin;
  std::mt19937 rng{42};
  double sigma_theta0 = 0.002, sigma_p0 = 0.01;      // initial: 0.1°, 1 cm
  double step_theta = 0.0005, step_p = 0.003;        // per frame: 0.03°, 3 mm
  double rate = 15.0;
  bool blind = false;                                 // no observations (propagation only)
  // marginalized clones: error and covariance
  std::vector<Eigen::Matrix<double, 6, 1>> errors;
  std::vector<Eigen::Matrix<double, 6, 6>> covs;
  size_t max_window = 0;
  std::function<void(std::vector<FrameObservation>&, int)> corrupt;

  /// `imu_T_cam`: the dataset's extrinsic when it differs from the truth (the plugin registers its
  /// estimate at configure time, starting from the dataset's).
  explicit Runner(const std::map<std::string, ParamValue>& overrides = {{"input", std::string("features")}},
                  const std::optional<Extrinsic>& imu_T_cam = std::nullopt) {
    k.mutableMeta().camera = sc.cam;
    k.mutableMeta().imu_T_cam = imu_T_cam ? *imu_T_cam : sc.imu_T_cam;
    plugin.setInstanceName("visual_msckf");
    k.on_marginalize = [this](const VariableConstPtr& v) {
      const auto pose = std::dynamic_pointer_cast<const PoseVar>(v);
      if (!pose) return;
      const PoseVar& c = *pose;
      const Eigen::Matrix<double, 6, 6> P = k.state().covariance().block<6, 6>(c.index(), c.index());
      const StampedPose s = sc.truth(c.time());
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() = logSO3(c.R_ItoG().transpose() * s.q.toRotationMatrix());  // R = R̂ Exp(δθ)
      e.tail<3>() = s.p - c.p();
      errors.push_back(e);
      covs.push_back(P);
    };
    plugin.configure(defaultParams(plugin, "visual_msckf", overrides), k);
  }
  void step(int frame) {
    const double t = frame / rate;
    std::normal_distribution<double> g(0.0, 1.0);
    auto gauss3 = [&](double s) {  // z, y, x: GCC's order for the former Vec3(g(rng), g(rng), g(rng))
      const double z = g(rng), y = g(rng), x = g(rng);
      return Vec3(s * x, s * y, s * z);
    };
    const StampedPose s = sc.truth(t);
    if (frame == 0) {
      Eigen::Matrix<double, 15, 15> P = Eigen::Matrix<double, 15, 15>::Identity() * 1e-4;
      P.topLeftCorner<3, 3>() = Mat3::Identity() * sigma_theta0 * sigma_theta0;
      P.block<3, 3>(3, 3) = Mat3::Identity() * sigma_p0 * sigma_p0;
      // Position error drawn first: GCC's (right-to-left) order for the former gauss3 arguments.
      const Vec3 dp = gauss3(sigma_p0), dtheta = gauss3(sigma_theta0);
      dvio::visual::testing::setImu(k, t, Quat(s.q.toRotationMatrix() * expSO3(-dtheta)), s.p - dp, sc.velocity(t), P);
    } else {
      const StampedPose s0 = sc.truth((frame - 1) / rate);
      const Vec3 wp = gauss3(step_p), wtheta = gauss3(step_theta);  // the same order
      dvio::visual::testing::propagate(k, t, s0.q.toRotationMatrix().transpose() * s.q.toRotationMatrix(), s.p - s0.p,
                                       wtheta, wp, step_theta * step_theta, step_p * step_p, sc.velocity(t));
    }
    auto obs = blind ? std::vector<FrameObservation>{} : sc.observe(t, rng, 1.0);
    if (corrupt) corrupt(obs, frame);
    plugin.processFrame(obs, k);
    max_window = std::max(max_window, k.state().clones().size());
  }
  void run(int frames) {
    for (int f = 0; f < frames; ++f) step(f);
  }
  double meanNees() const {
    double s = 0.0;
    for (size_t i = 0; i < errors.size(); ++i) s += errors[i].dot(covs[i].ldlt().solve(errors[i]));
    return errors.empty() ? 0.0 : s / static_cast<double>(errors.size());
  }
  double rmsPosition() const {
    double s = 0.0;
    for (const auto& e : errors) s += e.tail<3>().squaredNorm();
    return errors.empty() ? 0.0 : std::sqrt(s / static_cast<double>(errors.size()) / 3.0);
  }
  /// RMS of the change of the error over `span` marginalized clones (relative drift), position.
  double rmsRelative(int span, bool position) const {
    double s = 0.0;
    int n = 0;
    for (size_t i = static_cast<size_t>(span); i < errors.size(); ++i, ++n) {
      const Eigen::Matrix<double, 6, 1> d = errors[i] - errors[i - static_cast<size_t>(span)];
      s += position ? d.tail<3>().squaredNorm() : d.head<3>().squaredNorm();
    }
    return n ? std::sqrt(s / n / 3.0) : 0.0;
  }
  double rmsAngle() const {
    double s = 0.0;
    for (const auto& e : errors) s += e.head<3>().squaredNorm();
    return errors.empty() ? 0.0 : std::sqrt(s / static_cast<double>(errors.size()) / 3.0);
  }
};

}  // namespace

TEST(VisualPipeline, SlidingWindowUpdatesAreConsistentAndReduceDrift) {
  Runner run, blind;
  blind.blind = true;  // the same propagation errors without any visual update
  run.run(120);
  blind.run(120);
  const auto& st = run.plugin.statistics();
  EXPECT_EQ(run.max_window, 11u);  // after each frame: one clone in, the oldest out
  EXPECT_GT(run.k.updates, 5);
  EXPECT_GT(st.accepted, 500);
  EXPECT_LT(st.chi2_rejected, 0.1 * st.accepted);
  ASSERT_GT(run.errors.size(), 100u);
  // The random walk of the propagation (3 mm, 0.03° per frame) drifts 9.5 mm and 0.1° over ten
  // frames; the visual updates tie the clones together and cut that relative drift.
  EXPECT_LT(run.rmsRelative(10, true), 0.6 * blind.rmsRelative(10, true));
  EXPECT_LT(run.rmsRelative(10, false), 0.6 * blind.rmsRelative(10, false));
  // The errors of the marginalized clones agree with the covariance the filter claims: NEES of a
  // 6-dof error is 6 on average (consecutive clones are correlated, so the mean is noisy).
  const double nees = run.meanNees();
  EXPECT_GT(nees, 2.0);
  EXPECT_LT(nees, 12.0);
  for (double x : run.k.state().covariance().diagonal()) EXPECT_GE(x, 0.0);
}

TEST(VisualPipeline, QrAndInformationCompressionGiveTheSameEstimate) {
  Runner a({{"input", std::string("features")}, {"compression", std::string("qr")}});
  Runner b({{"input", std::string("features")}, {"compression", std::string("information")}});
  a.run(40);
  b.run(40);
  ASSERT_EQ(a.errors.size(), b.errors.size());
  for (size_t i = 0; i < a.errors.size(); ++i) EXPECT_LT((a.errors[i] - b.errors[i]).norm(), 1e-8);
}

TEST(VisualPipeline, OutlierTracksAreGatedOut) {
  Runner clean, dirty;
  // One track in ten zig-zags by 6 px from frame to frame (the tracker hopping between two spots
  // of a bubble): no point in space explains it.
  dirty.corrupt = [&](std::vector<FrameObservation>& obs, int frame) {
    for (auto& o : obs)
      if (o.id % 10 == 3 && frame % 2 == 1) o.uv.x() += 6.0 / 400.0;
  };
  clean.run(75);
  dirty.run(75);
  const auto& c = clean.plugin.statistics();
  const auto& d = dirty.plugin.statistics();
  // About a tenth of the features are bad; most of them are rejected by the per-feature test.
  EXPECT_GT(d.chi2_rejected - c.chi2_rejected, 0.07 * (c.accepted + c.chi2_rejected));
  EXPECT_GT(d.accepted, 0.85 * c.accepted);
  // The estimate stays about as good as without the outliers.
  EXPECT_LT(dirty.rmsRelative(10, true), 1.3 * clean.rmsRelative(10, true) + 0.001);
  EXPECT_LT(dirty.meanNees(), 12.0);
}

namespace {
/// Records what the MSCKF hands to a feature refiner, and checks it against the truth.
struct RecordingRefiner final : FeatureRefiner {
  const Scenario* sc = nullptr;
  int calls = 0, near_truth = 0, anchor_ok = 0, times_ok = 0;
  std::vector<double> error;
  std::vector<std::set<double>> obs_times;
  std::vector<std::vector<double>> window;
  bool poison = false;
  bool refine(FeatureEstimate& f, const State& s, const Kernel&) override {
    ++calls;
    error.push_back((f.p_G - sc->points[static_cast<size_t>(f.id)]).norm());
    if (f.observations.count(f.anchor_time)) ++anchor_ok;
    bool in_window = true;
    std::set<double> t;
    for (const auto& [time, uv] : f.observations) {
      in_window = in_window && s.clone(time) != nullptr;
      t.insert(time);
    }
    times_ok += in_window ? 1 : 0;
    obs_times.push_back(t);
    std::vector<double> w;
    for (const auto& [time, c] : s.clones()) w.push_back(time);
    window.push_back(w);
    if (poison && f.id % 2 == 0) {
      f.p_G = Vec3::Constant(std::nan(""));
      return true;
    }
    return false;
  }
};
}  // namespace

TEST(VisualPipeline, RefinersSeeEveryTriangulatedFeature) {
  Runner run;
  RecordingRefiner ref;
  ref.sc = &run.sc;
  run.k.addRefiner(&ref);
  run.run(60);
  const auto& st = run.plugin.statistics();
  EXPECT_EQ(ref.calls, st.accepted + st.chi2_rejected + st.projection_rejected);
  EXPECT_GT(ref.calls, 100);
  EXPECT_EQ(ref.anchor_ok, ref.calls);
  EXPECT_EQ(ref.times_ok, ref.calls);
  // Triangulated close to the true point, 1.6 m away, from clones that drift by a few mm.
  std::sort(ref.error.begin(), ref.error.end());
  // (The clones' own absolute error, about 1-2 cm, moves the points with them.)
  EXPECT_LT(ref.error[ref.error.size() / 2], 0.08);
  EXPECT_LT(ref.error[ref.error.size() * 8 / 10], 0.15);
}

TEST(VisualPipeline, ANonFiniteRefinementIsSkippedNotUsed) {
  Runner run;
  RecordingRefiner ref;
  ref.sc = &run.sc;
  ref.poison = true;
  run.k.addRefiner(&ref);
  run.run(45);
  EXPECT_GT(run.plugin.statistics().refined, 0);
  EXPECT_TRUE(run.k.state().covariance().allFinite());
  EXPECT_TRUE(run.k.state().imu.p->value().allFinite());
  for (const auto& [t, c] : run.k.state().clones()) EXPECT_TRUE(c->p().allFinite());
}

namespace {
/// A keyframe-like policy: every third frame is a clone, at most 5; when full, the oldest leaves
/// and its features are updated with the oldest and the second-latest clones only (paper §III.F).
struct EveryThirdPolicy final : ClonePolicy {
  int frame = 0, accepted = 0, plans = 0;
  bool acceptFrame(const FrameSummary& f, const State&) override {
    EXPECT_GE(f.tracked, 0);
    EXPECT_LE(f.lost, f.previous);
    const bool yes = frame++ % 3 == 0;
    accepted += yes;
    return yes;
  }
  bool needsMarginalization(const State& s) const override { return s.clones().size() > 5; }
  MarginalizationPlan planMarginalization(const State& s) override {
    ++plans;
    MarginalizationPlan p;
    auto it = s.clones().begin();
    p.remove_time = it->first;
    auto last = s.clones().rbegin();
    ++last;
    p.measurement_times = {p.remove_time, last->first};
    return p;
  }
};
}  // namespace

TEST(VisualPipeline, AClonePolicyReplacesTheSlidingWindow) {
  Runner run;
  EveryThirdPolicy policy;
  RecordingRefiner ref;
  ref.sc = &run.sc;
  run.k.setClonePolicy(&policy);
  run.k.addRefiner(&ref);
  run.run(60);
  EXPECT_EQ(policy.accepted, 20);
  EXPECT_EQ(run.plugin.statistics().clones, 20);
  EXPECT_EQ(run.max_window, 5u);
  EXPECT_EQ(policy.plans, 20 - 5);
  // Features of the clone that leaves are updated with exactly two measurements: the oldest and
  // the second-latest clone of the window at that moment.
  int two = 0;
  for (size_t i = 0; i < ref.obs_times.size(); ++i) {
    const auto& w = ref.window[i];
    if (ref.obs_times[i] == std::set<double>{w.front(), w[w.size() - 2]}) ++two;
  }
  EXPECT_GT(two, 50);
  EXPECT_GT(run.plugin.statistics().accepted, 50);
}

// The plugin has no divergence guard of its own: the kernel's one guard (FilterCore::checkHealth,
// filter.max_velocity / filter.max_position_sigma) runs after every measurement of every plugin
// (tests/core/test_filter_core.cpp, Health.*).

TEST(VisualPipeline, ReportsTrackStatistics) {
  Runner run;
  std::map<long, int> last;  // id -> last frame seen
  long total = 0, tracks = 0;
  int frames = 50;
  run.corrupt = [&](std::vector<FrameObservation>& obs, int frame) {
    for (const auto& o : obs) {
      auto it = last.find(o.id);
      if (it == last.end() || it->second != frame - 1) ++tracks;  // a new contiguous track
      last[o.id] = frame;
    }
    total += static_cast<long>(obs.size());
  };
  run.run(frames);
  run.plugin.finish(run.k);
  // Mean track length: frames per contiguous stretch of observations of one id.
  const double expected_len = static_cast<double>(total) / static_cast<double>(tracks);
  EXPECT_NEAR(run.k.reports.at("visual_msckf.mean_track_length"), expected_len, 1e-9);
  EXPECT_NEAR(run.k.reports.at("visual_msckf.features_per_frame"), static_cast<double>(total) / frames, 1e-9);
  EXPECT_EQ(run.k.reports.at("visual_msckf.frames"), frames);
  EXPECT_EQ(run.k.reports.at("visual_msckf.features_updated"), run.plugin.statistics().accepted);
}

TEST(VisualPipeline, CameraExtrinsicIsCalibratedWhenEstimated) {
  // The dataset's imu_T_cam is off by 1° and 2.2 cm; the filter estimates it.  The extrinsic is
  // observable only with rotation (a common rotation of every camera is otherwise the clones'
  // orientation), so the vehicle rolls, pitches and yaws by 0.2-0.5 rad here.
  const std::map<std::string, ParamValue> params{{"input", std::string("features")},
                                                 {"estimate_extrinsics", true},
                                                 {"extrinsic_sigma_rot", 0.03},
                                                 {"extrinsic_sigma_pos", 0.05}};
  const Extrinsic truth = Runner().sc.imu_T_cam;
  Extrinsic wrong = truth;
  wrong.q = Quat(truth.R() * expSO3(Vec3(0.0, 0.0175, 0.0)));
  wrong.p = truth.p + Vec3(0.02, 0.0, -0.01);
  Runner run(params, wrong);
  run.sc.rot_amp = Vec3(0.3, 0.2, 0.5);
  run.sc.rot_freq = Vec3(1.1, 0.9, 0.7);
  run.run(120);
  const auto q = std::dynamic_pointer_cast<const RotationVar>(run.k.state().calibrationVar("visual_msckf.R_CtoI"));
  const auto p = std::dynamic_pointer_cast<const Vec3Var>(run.k.state().calibrationVar("visual_msckf.p_CinI"));
  ASSERT_TRUE(q && p);
  const double rot_err = logSO3(q->R().transpose() * truth.R()).norm();
  const double pos_err = (p->value() - truth.p).norm();
  const Mat3 Pq = run.k.state().covariance().block<3, 3>(q->index(), q->index());
  EXPECT_LT(rot_err, 0.4 * 0.0175);
  EXPECT_LT(pos_err, 0.7 * std::hypot(0.02, 0.01));
  EXPECT_LT(std::sqrt(Pq.diagonal().maxCoeff()), 0.2 * 0.03);  // the prior shrank
  EXPECT_LT(rot_err, 3.0 * std::sqrt(Pq.trace()));           // and agrees with the error
}

TEST(VisualPipeline, BadParametersNameTheKey) {
  FakeKernel k;
  VisualMsckf plugin;
  plugin.setInstanceName("cam_front");
  try {
    plugin.configure(defaultParams(plugin, "cam_front", {{"sigma_px", -1.0}}), k);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plugins.cam_front.sigma_px"), std::string::npos) << e.what();
  }
  EXPECT_THROW(plugin.configure(defaultParams(plugin, "cam_front", {{"max_depth", 0.1}}), k), InputError);
  EXPECT_THROW(plugin.configure(defaultParams(plugin, "cam_front", {{"downsample", 2.0}}), k), InputError);
  EXPECT_THROW(plugin.configure(defaultParams(plugin, "cam_front", {{"chi2_percentile", 1.5}}), k), InputError);
  EXPECT_THROW(plugin.configure(defaultParams(plugin, "cam_front", {{"max_iterations", std::int64_t{0}}}), k), InputError);
  EXPECT_THROW(plugin.configure(defaultParams(plugin, "cam_front", {{"iteration_tolerance", 0.0}}), k), InputError);
}

TEST(VisualPipeline, InputSelectsTheSubscriptions) {
  for (const auto& [mode, expected] : std::vector<std::pair<std::string, std::set<std::string>>>{
           {"auto", {"camera", "features"}}, {"camera", {"camera"}}, {"features", {"features"}}}) {
    FakeKernel k;
    VisualMsckf plugin;
    plugin.setInstanceName("visual_msckf");
    plugin.configure(defaultParams(plugin, "visual_msckf", {{"input", mode}}), k);
    EXPECT_EQ(std::set<std::string>(k.subscriptions.begin(), k.subscriptions.end()), expected) << mode;
  }
}

TEST(VisualPipeline, CameraFramesThatCannotBeUsedAreReported) {
  FakeKernel k;
  k.mutableMeta().camera.width = 808;
  k.mutableMeta().camera.height = 620;
  VisualMsckf plugin;
  plugin.setInstanceName("visual_msckf");
  plugin.configure(defaultParams(plugin, "visual_msckf", {{"input", std::string("camera")}}), k);
  // Unreadable file: a warning, the frame is skipped (no clone).
  CameraFrame missing(0.1, "images/000001.png", [] { return cv::Mat(); });
  plugin.onMeasurement(missing, k);
  EXPECT_EQ(k.state().clones().size(), 0u);
  // An image of the wrong size: an input error naming the file.
  CameraFrame wrong(0.2, "images/000002.png", [] { return cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)); });
  try {
    plugin.onMeasurement(wrong, k);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("images/000002.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("640x480"), std::string::npos) << e.what();
  }
}

TEST(VisualPipeline, SaveTracksWritesOneImagePerFrame) {
  const std::string dir = std::string(DVIO_TEST_BUILD_DIR) + "/visual_tracks_test";
  std::filesystem::remove_all(dir);
  Runner run({{"input", std::string("features")}, {"save_tracks_dir", dir}});
  run.run(4);
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) n += e.path().extension() == ".png";
  EXPECT_EQ(n, 4);
  std::filesystem::remove_all(dir);
}


namespace {

/// The window's maximum a posteriori, solved by the test on its own: Gauss-Newton over the clone
/// errors δ (R = R̂ Exp(δθ), p = p̂ + δp) and the feature positions, with central-difference
/// Jacobians, minimizing ‖δ‖²_P⁻¹ + Σ ‖(h_px(x ⊞ δ, f) − z_px) / σ_px‖².
std::vector<Vec3> windowMap(const std::vector<ClonePose>& prior, const Eigen::MatrixXd& P,
                            const std::map<long, std::map<int, Eigen::Vector2d>>& tracks, const Vec3* points,
                            const CameraModel& cam, const CameraExtrinsic& ext) {
  const int nc = static_cast<int>(prior.size());
  const int nf = static_cast<int>(tracks.size());
  const int n = 6 * nc + 3 * nf;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  {
    int i = 0;
    for (const auto& [id, obs] : tracks) x.segment<3>(6 * nc + 3 * i++) = points[id];  // a starting guess
  }
  const Eigen::MatrixXd Linv = P.llt().matrixL().solve(Eigen::MatrixXd::Identity(6 * nc, 6 * nc));
  int m = 6 * nc;
  for (const auto& [id, obs] : tracks) m += 2 * static_cast<int>(obs.size());
  auto residual = [&](const Eigen::VectorXd& v) {
    Eigen::VectorXd r(m);
    r.head(6 * nc) = Linv * v.head(6 * nc);
    int row = 6 * nc, i = 0;
    for (const auto& [id, obs] : tracks) {
      const Vec3 f = v.segment<3>(6 * nc + 3 * i++);
      for (const auto& [k, uv] : obs) {
        const ClonePose& c0 = prior[static_cast<size_t>(k)];
        const ClonePose c{c0.R_ItoG * expSO3(v.segment<3>(6 * k)), c0.p_IinG + v.segment<3>(6 * k + 3)};
        const Vec3 pc = pointInCamera(c, ext, f);
        r.segment<2>(row) = cam.project(pc.head<2>() / pc.z()) - cam.project(uv);
        row += 2;
      }
    }
    return r;
  };
  for (int it = 0; it < 20; ++it) {
    const Eigen::VectorXd r0 = residual(x);
    Eigen::MatrixXd J(m, n);
    for (int j = 0; j < n; ++j) {
      const double h = 1e-6;
      Eigen::VectorXd xp = x, xm = x;
      xp(j) += h;
      xm(j) -= h;
      J.col(j) = (residual(xp) - residual(xm)) / (2 * h);
    }
    const Eigen::VectorXd dx = -(J.transpose() * J).ldlt().solve(J.transpose() * r0);
    x += dx;
    if (dx.norm() < 1e-9) break;
  }
  std::vector<Vec3> p(static_cast<size_t>(nc));
  for (int k = 0; k < nc; ++k) p[static_cast<size_t>(k)] = prior[static_cast<size_t>(k)].p_IinG + x.segment<3>(6 * k + 3);
  return p;
}

/// Ten frames of a slow start (0.1 m/s: a 6 cm window whose relative poses the prior knows to about
/// a quarter of the baseline), then a frame without features: every track ends and the window makes
/// one update.  Returns the largest distance between the plugin's posterior clone positions and the
/// window's MAP, as a fraction of the window's extent.
double distanceFromTheMap(int max_iterations, unsigned seed, double tolerance = 0.05) {
  Runner r({{"input", std::string("features")}, {"max_clones", std::int64_t{12}},
            {"max_iterations", std::int64_t{max_iterations}}, {"chi2_multiplier", 1000.0},
            {"max_condition", 1e9}, {"iteration_tolerance", tolerance}});
  r.rng.seed(seed);
  r.sc.speed = 0.1;
  r.step_p = 0.004;
  const int frames = 10;
  // Only points seen in every frame, so that no track ends (and updates) before the last frame.
  std::set<long> always;
  for (size_t i = 0; i < r.sc.points.size(); ++i) always.insert(static_cast<long>(i));
  for (int f = 0; f < frames; ++f) {
    std::mt19937 quiet(0);
    std::set<long> seen;
    for (const auto& o : r.sc.observe(f / r.rate, quiet, 0.0)) seen.insert(o.id);
    for (auto it = always.begin(); it != always.end();) it = seen.count(*it) ? std::next(it) : always.erase(it);
  }
  while (always.size() > 40) always.erase(std::prev(always.end()));  // the test's own solver stays small
  std::map<long, std::map<int, Eigen::Vector2d>> tracks;
  std::vector<ClonePose> prior;
  std::vector<VariableConstPtr> clones;
  Eigen::MatrixXd P;
  r.corrupt = [&](std::vector<FrameObservation>& obs, int frame) {
    if (frame < frames) {
      std::vector<FrameObservation> kept;
      for (const auto& o : obs)
        if (always.count(o.id)) kept.push_back(o);
      for (const auto& o : kept) tracks[o.id][frame] = o.uv;
      obs = kept;
      return;
    }
    obs.clear();  // the last frame: every track ends
    for (const auto& [t, c] : r.k.state().clones()) {
      prior.push_back({c->R_ItoG(), c->p()});
      clones.push_back(c);
    }
    P = r.k.state().marginalCovariance(clones);
  };
  r.run(frames + 1);
  EXPECT_EQ(r.plugin.statistics().updates, 1);
  EXPECT_EQ(r.plugin.statistics().accepted, 40);
  if (max_iterations == 1) {
    EXPECT_EQ(r.plugin.statistics().relinearizations, 0);
  }
  EXPECT_EQ(prior.size(), static_cast<size_t>(frames));
  const CameraExtrinsic ext{r.sc.imu_T_cam.R(), r.sc.imu_T_cam.p};
  const std::vector<Vec3> map = windowMap(prior, P, tracks, r.sc.points.data(), r.sc.cam, ext);
  Vec3 mean = Vec3::Zero();
  for (const auto& q : map) mean += q;
  mean /= static_cast<double>(map.size());
  double extent = 0.0, worst = 0.0;
  for (size_t k = 0; k < map.size(); ++k) {
    extent = std::max(extent, (map[k] - mean).norm());
    worst = std::max(worst, (std::static_pointer_cast<const PoseVar>(clones[k])->p() - map[k]).norm());
  }
  return worst / extent;
}

}  // namespace

// The iterated update's fixed point is the window's MAP (Gauss-Newton on the prior and the
// reprojection errors); the plain EKF update, linearized at a prior that gets the small baseline
// wrong by a quarter, lands most of the window's extent away from it.
TEST(VisualPipeline, TheIteratedUpdateConvergesToTheWindowsMaximumAPosteriori) {
  for (unsigned seed : {1u, 3u}) {
    SCOPED_TRACE(seed);
    EXPECT_GT(distanceFromTheMap(1, seed), 0.5);          // max_iterations 1: the plain EKF update
    EXPECT_LT(distanceFromTheMap(3, seed), 0.05);         // the defaults: 3 linearizations, 5 %
    EXPECT_LT(distanceFromTheMap(10, seed, 1e-4), 3e-3);  // converged
  }
}

// Issue 25 item 5: the iterated update's step (VisualMsckf::windowStep) is the kernel's preview of
// the update on the window, Kernel::previewUpdate, instead of the plugin's own Kalman gain.  The
// identity it rests on: the window's part of the full-state K (r + H δ) equals the step computed on
// the window's marginal covariance alone, P_w Hᵀ (H P_w Hᵀ + I)⁻¹ (r + H δ) (what windowStep
// computed before), because H has no columns outside the window.
TEST(VisualPipeline, TheIterateStepIsTheKernelsPreviewOfTheWindowUpdate) {
  FakeKernel k;
  k.setImuState(0.0, Quat(Eigen::AngleAxisd(0.3, Vec3(0.2, 0.5, 1.0).normalized())), Vec3(1.0, 2.0, -3.0),
                Vec3(0.5, 0.0, 0.1), Vec3::Zero(), Vec3::Zero(), 0.05);
  std::vector<VariableConstPtr> window;
  for (int i = 0; i < 3; ++i) {
    k.mutableState().time = 0.1 * i;
    window.push_back(k.cloneCurrent());
  }
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  const int rows = 10, cols = 18;
  Eigen::MatrixXd H(rows, cols);
  for (int i = 0; i < H.size(); ++i) H.data()[i] = g(rng);
  Eigen::VectorXd r(rows), delta(cols);
  for (int i = 0; i < rows; ++i) r(i) = 0.1 * g(rng);
  for (int i = 0; i < cols; ++i) delta(i) = 0.01 * g(rng);
  Linearization lin(rows);
  for (int c = 0; c < 3; ++c) lin.add(window[static_cast<size_t>(c)], H.middleCols(6 * c, 6));
  lin.residual() = r + H * delta;
  lin.noise().setIdentity();  // whitened rows, as the visual update's
  UpdatePreview p;
  k.previewUpdate(lin, p);
  ASSERT_TRUE(p.ok());
  Eigen::VectorXd step;
  p.on(window, step);
  const Eigen::MatrixXd Pw = k.state().marginalCovariance(window);
  const Eigen::MatrixXd S = H * Pw * H.transpose() + Eigen::MatrixXd::Identity(rows, rows);
  const Eigen::VectorXd expected = Pw * H.transpose() * S.ldlt().solve(r + H * delta);
  EXPECT_LT((step - expected).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + expected.cwiseAbs().maxCoeff()));
}
