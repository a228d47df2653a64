#include "visual_msckf/visual_msckf.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <unordered_set>

#include "dvio/camera_frame.hpp"
#include "dvio/error.hpp"
#include "dvio/observability.hpp"
#include "visual_msckf/track_drawing.hpp"

namespace dvio::visual {

namespace {
std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

/// q-quantile of `v` by nearest rank (the smallest value with at least q n values at or below
/// it), reordering `v`.  v must not be empty.
double quantile(std::vector<double>& v, double q) {
  const double rank = std::ceil(q * static_cast<double>(v.size()));
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::max(1.0, rank)) - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
}  // namespace

VisualMsckf::VisualMsckf()
    : SensorPlugin({"visual_msckf", "0.2.0",
                    "Visual MSCKF update (paper Sec. III.E) with a CLAHE + KLT front end or simulated tracks",
                    {Role::SensorUpdate}}) {}

void VisualMsckf::declare(ParamSchema& s) const {
  s.add("input", "auto", "measurement stream: camera images, features.csv tracks, or auto (the first to arrive)",
        {"auto", "camera", "features"});
  s.add("sigma_px", 1.0, "px", "feature measurement noise (pixel residuals through the camera model, camera.model)");
  s.add("max_clones", 11, "", "sliding window size when no clone-policy plugin is configured");
  s.add("min_observations", 3, "", "fewest clone observations of a feature for an update (2 when a plan uses 2 clones)");
  s.add("max_condition", 1e4, "", "triangulation: largest condition number of the linear normal matrix");
  s.add("min_depth", 0.3, "m", "triangulation: nearest feature depth in the anchor camera");
  s.add("max_depth", 10.0, "m", "triangulation: farthest feature depth in the anchor camera");
  s.add("chi2_percentile", 0.95, "", "per-feature chi-square test percentile");
  s.add("max_iterations", 3, "",
        "iterated update: most linearizations of one update (1: the plain EKF update); it relinearizes at the "
        "updated window while the update moves the window's geometry by more than iteration_tolerance");
  s.add("iteration_tolerance", 0.05, "",
        "iterated update: relinearize while the update moves the clones relative to each other by more than "
        "this fraction of the window's extent");
  s.add("chi2_multiplier", 1.0, "", "per-feature chi-square threshold = multiplier * quantile");
  s.add("compression", "information", "stacked-update compression: QR of the stack, or its square-root information factor",
        {"information", "qr"});
  s.add("estimate_extrinsics", false, "estimate the camera-IMU extrinsic (imu_T_cam) as calibration variables");
  s.add("frame", "cam",
        "sensor frame the estimated camera extrinsic is registered under (dvl_enhancer's camera_frame finds it)");
  s.add("extrinsic_sigma_rot", 0.01, "rad", "prior standard deviation of the extrinsic rotation");
  s.add("extrinsic_sigma_pos", 0.01, "m", "prior standard deviation of the extrinsic translation");
  s.add("save_tracks_dir", "", "folder for images with the tracked features drawn (empty: off; --save-tracks)");
  s.add("profile_stages", false,
        "time every frame's stages (decode, CLAHE, pyramid, track, RANSAC, detect, update, enhancer) and "
        "report their median, 95th percentile and mean in the run summary");
  // front end (paper Sec. V; values of the published implementation)
  s.add("downsample", 1.0, "", "image scale factor before tracking (0.5 for 1616x1240 images)");
  s.add("clahe", true, "apply CLAHE before tracking");
  s.add("clahe_clip", 10.0, "", "CLAHE clip limit");
  s.add("clahe_tiles", 8, "", "CLAHE tiles per image side");
  s.add("detector", "fast", "corner detector for new features", {"fast", "shi_tomasi"});
  s.add("fast_threshold", 15, "", "FAST intensity threshold");
  s.add("grid_cols", 5, "", "detection grid columns");
  s.add("grid_rows", 3, "", "detection grid rows");
  s.add("max_features", 250, "", "features kept per frame (detection tops up to this)");
  s.add("detect_min_missing", 20, "",
        "detect new features only when at least this many are missing from max_features (1: every frame)");
  s.add("min_distance_px", 8.0, "px", "minimum distance between features");
  s.add("klt_window", 16, "px", "KLT window side (a multiple of 8 is fastest: OpenCV's KLT vectorizes 8 columns)");
  s.add("klt_levels", 3, "", "KLT pyramid levels above the base image");
  s.add("klt_iterations", 10, "", "KLT iterations per level");
  s.add("klt_epsilon", 0.01, "px", "KLT convergence threshold");
  s.add("fb_threshold_px", 1.0, "px", "forward-backward check: largest distance back to the start");
  s.add("fb_levels", 1, "", "pyramid levels above the base of the backward track (-1: klt_levels)");
  s.add("ransac_threshold_px", 1.0, "px", "fundamental-matrix RANSAC threshold");
  s.add("ransac_confidence", 0.999, "", "fundamental-matrix RANSAC confidence");
  // Physically sensible ranges (issue 17); values outside are file:line errors.
  s.range("sigma_px", 0.001, 100.0);
  s.range("max_clones", 2.0, 1000.0);
  s.range("min_observations", 2.0, 1000.0);
  s.range("max_condition", 1.0, 1e12);
  s.range("min_depth", 0.001, 1000.0);
  s.range("max_depth", 0.001, 1e5);
  s.range("chi2_percentile", 1e-6, 0.999999999);
  s.range("chi2_multiplier", 0.01, 1000.0);
  s.range("max_iterations", 1.0, 50.0);
  s.range("iteration_tolerance", 1e-6, 10.0);
  s.range("extrinsic_sigma_rot", 1e-6, 3.2);
  s.range("extrinsic_sigma_pos", 1e-6, 10.0);
  s.range("downsample", 0.01, 1.0);
  s.range("clahe_clip", 0.01, 1000.0);
  s.range("clahe_tiles", 1.0, 64.0);
  s.range("fast_threshold", 1.0, 255.0);
  s.range("grid_cols", 1.0, 100.0);
  s.range("grid_rows", 1.0, 100.0);
  s.range("max_features", 8.0, 10000.0);
  s.range("detect_min_missing", 1.0, 10000.0);
  s.range("min_distance_px", 0.5, 200.0);
  s.range("klt_window", 3.0, 101.0);
  s.range("klt_levels", 0.0, 8.0);
  s.range("klt_iterations", 1.0, 1000.0);
  s.range("klt_epsilon", 1e-6, 10.0);
  s.range("fb_threshold_px", 0.01, 100.0);
  s.range("fb_levels", -1.0, 8.0);
  s.range("ransac_threshold_px", 0.01, 100.0);
  s.range("ransac_confidence", 0.5, 0.999999999);
}

void VisualMsckf::configure(const Params& p, Kernel& kernel) {
  // Every rejected value names the file, line and key (Params::invalid and its checks).
  const std::string in = p.get<std::string>("input");
  input_ = in == "camera" ? Input::Camera : in == "features" ? Input::Features : Input::Auto;
  sigma_px_ = p.positive("sigma_px");
  max_clones_ = p.atLeast("max_clones", 2);
  min_observations_ = p.atLeast("min_observations", 2);
  tri_opt_.max_condition = p.positive("max_condition");
  tri_opt_.min_depth = p.positive("min_depth");
  tri_opt_.max_depth = p.positive("max_depth");
  if (tri_opt_.max_depth <= tri_opt_.min_depth)
    throw p.invalid("max_depth", "must be larger than min_depth (" + num(tri_opt_.min_depth) + ")");
  update_opt_.chi2_percentile = p.fraction("chi2_percentile");
  update_opt_.chi2_multiplier = p.positive("chi2_multiplier");
  max_iterations_ = p.atLeast("max_iterations", 1);
  iteration_tolerance_ = p.positive("iteration_tolerance");
  compression_ = p.get<std::string>("compression") == "qr" ? Compression::Qr : Compression::Information;
  update_opt_.stack = compression_ == Compression::Qr;  // the information form needs no rows
  estimate_extrinsics_ = p.get<bool>("estimate_extrinsics");
  frame_ = p.get<std::string>("frame");
  if (frame_.empty()) throw p.invalid("frame", "is empty; it names the camera's sensor frame, e.g. cam");
  ext_sigma_rot_ = p.positive("extrinsic_sigma_rot");
  ext_sigma_pos_ = p.positive("extrinsic_sigma_pos");
  save_tracks_dir_ = p.get<std::string>("save_tracks_dir");
  profile_stages_ = p.get<bool>("profile_stages");

  fe_opt_.downsample = p.get<double>("downsample");
  if (!(fe_opt_.downsample > 0.0 && fe_opt_.downsample <= 1.0))
    throw p.invalid("downsample", "must be in (0, 1] (got " + num(fe_opt_.downsample) + ")");
  fe_opt_.clahe = p.get<bool>("clahe");
  fe_opt_.clahe_clip = p.positive("clahe_clip");
  fe_opt_.clahe_tiles = p.atLeast("clahe_tiles", 1);
  fe_opt_.detector = p.get<std::string>("detector");
  fe_opt_.fast_threshold = p.atLeast("fast_threshold", 1);
  fe_opt_.grid_cols = p.atLeast("grid_cols", 1);
  fe_opt_.grid_rows = p.atLeast("grid_rows", 1);
  fe_opt_.max_features = p.atLeast("max_features", 8);
  fe_opt_.detect_min_missing = p.atLeast("detect_min_missing", 1);
  if (fe_opt_.detect_min_missing > fe_opt_.max_features)
    throw p.invalid("detect_min_missing", "must not exceed max_features (" + std::to_string(fe_opt_.max_features) + ")");
  fe_opt_.min_distance_px = p.positive("min_distance_px");
  fe_opt_.klt_window = p.atLeast("klt_window", 3);
  fe_opt_.klt_levels = p.atLeast("klt_levels", 0);
  fe_opt_.klt_iterations = p.atLeast("klt_iterations", 1);
  fe_opt_.klt_epsilon = p.positive("klt_epsilon");
  fe_opt_.fb_threshold_px = p.positive("fb_threshold_px");
  fe_opt_.fb_levels = p.atLeast("fb_levels", -1);
  fe_opt_.ransac_threshold_px = p.positive("ransac_threshold_px");
  fe_opt_.ransac_confidence = p.fraction("ransac_confidence");
  triangulator_ = Triangulator(tri_opt_);

  meta_ = kernel.meta();
  time_offset_ = meta_.time_offset_camera;
  if (input_ != Input::Features) kernel.subscribe(*this, mtype::kCamera);
  if (input_ != Input::Camera) kernel.subscribe(*this, mtype::kFeatures);
  if (input_ != Input::Auto) lockInput(input_, kernel);
  if (estimate_extrinsics_) registerExtrinsic(kernel);
}

void VisualMsckf::lockInput(Input which, Kernel& kernel) {
  active_ = which;
  meta_ = kernel.meta();  // the dataset is open by the first measurement
  time_offset_ = meta_.time_offset_camera;
  CameraModel cam = meta_.camera;
  if (which == Input::Camera) {
    try {
      front_end_ = std::make_unique<KltFrontEnd>(meta_.camera, fe_opt_);
    } catch (const std::invalid_argument& e) {
      throw InputError(key("detector") + ": " + e.what() + ".");
    }
    cam = front_end_->trackingCamera();
  }
  // The pixel noise is given at the tracking resolution: the update takes pixel residuals through
  // that camera's lens model (whose Jacobian carries the noise onto the normalized plane).
  update_opt_.camera = cam;
  update_opt_.sigma_px = sigma_px_;
  update_opt_.sigma_u = sigma_px_ / cam.fx;
  update_opt_.sigma_v = sigma_px_ / cam.fy;
  builder_ = std::make_unique<MsckfUpdateBuilder>(update_opt_);
}

CameraExtrinsic VisualMsckf::extrinsic() const {
  CameraExtrinsic e;
  if (ext_q_ && ext_p_) {
    e.R_CtoI = ext_q_->R();
    e.p_CinI = ext_p_->value();
  } else {
    e.R_CtoI = meta_.imu_T_cam.R();
    e.p_CinI = meta_.imu_T_cam.p;
  }
  return e;
}

void VisualMsckf::registerExtrinsic(Kernel& kernel) {
  // Registered at configure time, as everything a plugin owns (the two-phase life cycle), so that a
  // plugin using the camera frame's extrinsic (dvl_enhancer) binds it at start.  Its initial value
  // is meta.yaml's imu_T_cam, the value the fixed extrinsic takes.
  const DatasetMeta& meta = kernel.meta();
  const auto q = std::make_shared<RotationVar>(instanceName() + ".R_CtoI", meta.imu_T_cam.q);
  const auto t = std::make_shared<Vec3Var>(instanceName() + ".p_CinI", meta.imu_T_cam.p);
  kernel.registerCalibration(*this, {CalibrationKind::ExtrinsicRotation, frame_}, q,
                             Eigen::Matrix3d::Identity() * ext_sigma_rot_ * ext_sigma_rot_);
  kernel.registerCalibration(*this, {CalibrationKind::ExtrinsicTranslation, frame_}, t,
                             Eigen::Matrix3d::Identity() * ext_sigma_pos_ * ext_sigma_pos_);
  ext_q_ = q;
  ext_p_ = t;
}

void VisualMsckf::onMeasurement(const Measurement& m, Kernel& kernel) {
  if (m.type == mtype::kCamera) {
    if (active_ == Input::Auto) lockInput(Input::Camera, kernel);
    if (active_ != Input::Camera) return;
    const CameraFrame& frame = as<CameraFrame>(m);
    const Clock::time_point t0 = Clock::now();
    const cv::Mat image = frame.image();
    const Clock::time_point t1 = Clock::now();
    if (image.empty()) {
      kernel.logger().log(LogLevel::Warn, instanceName(),
                          "cannot read image '" + frame.path + "' at t = " + num(m.t) + " s; frame skipped");
      return;
    }
    try {
      front_end_->process(image);
    } catch (const std::invalid_argument& e) {
      throw InputError((frame.path.empty() ? std::string("camera frame") : frame.path) + " (t = " + num(m.t) +
                       " s): " + e.what() + ".");
    }
    const FrontEndStats& fs = front_end_->lastStats();
    stats_.fe_previous += fs.previous;
    stats_.fe_fb += fs.fb;
    stats_.fe_inliers += fs.inliers;
    stats_.fe_kept += fs.kept;
    std::vector<FrameObservation> obs;
    obs.reserve(front_end_->points().size());
    for (const auto& tp : front_end_->points()) obs.push_back({tp.id, tp.uv, tp.px, tp.prev_px, tp.age});
    const Clock::time_point t2 = Clock::now();
    processFrame(obs, kernel, &front_end_->lastImage());
    if (profile_stages_) {
      const Clock::time_point t3 = Clock::now();
      const FrontEndTimes& ft = front_end_->lastTimes();
      FrameStageTimes& st = stage_times_.back();  // processFrame added it
      st.decode = seconds(t0, t1);
      st.clahe = ft.clahe;
      st.pyramid = ft.pyramid;
      st.track = ft.track;
      st.ransac = ft.ransac;
      st.detect = ft.detect;
      st.update = seconds(t2, t3) - st.enhancer;
      st.total = seconds(t0, t3);
    }
  } else if (m.type == mtype::kFeatures) {
    if (active_ == Input::Auto) lockInput(Input::Features, kernel);
    if (active_ != Input::Features) return;
    const FeatureFrame& frame = as<FeatureFrame>(m);
    std::vector<FrameObservation> obs;
    obs.reserve(frame.observations.size());
    for (const auto& o : frame.observations) {
      if (!std::isfinite(o.u) || !std::isfinite(o.v)) continue;
      FrameObservation f;
      f.id = o.id;
      f.uv = Eigen::Vector2d(o.u, o.v);
      const Eigen::Vector2d px = meta_.camera.project(f.uv);
      f.px = f.prev_px = cv::Point2f(static_cast<float>(px.x()), static_cast<float>(px.y()));
      const FeatureTrack* tr = db_.find(o.id);
      f.age = tr ? tr->frames_tracked : 0;
      obs.push_back(f);
    }
    const Clock::time_point t0 = Clock::now();
    processFrame(obs, kernel, nullptr);
    if (profile_stages_) {
      FrameStageTimes& st = stage_times_.back();
      st.total = seconds(t0, Clock::now());
      st.update = st.total - st.enhancer;
    }
  }
}

void VisualMsckf::processFrame(const std::vector<FrameObservation>& obs, Kernel& kernel, const cv::Mat* image) {
  if (!builder_) lockInput(input_ == Input::Auto ? Input::Features : input_, kernel);
  const State& s = kernel.state();
  const double t = s.time;
  ++stats_.frames;
  stats_.features_seen += static_cast<long>(obs.size());
  enhancer_seconds_ = 0.0;

  // What the front end saw, for the clone policy (the keyframe criteria of §III.F).
  FrameSummary fs;
  fs.t = t;
  fs.tracked = static_cast<int>(obs.size());
  fs.previous = static_cast<int>(previous_ids_.size());
  {
    std::unordered_set<long> now;
    now.reserve(obs.size() * 2);
    for (const auto& o : obs) now.insert(o.id);
    for (long id : previous_ids_) fs.lost += now.count(id) ? 0 : 1;
    previous_ids_.clear();
    for (const auto& o : obs) previous_ids_.push_back(o.id);
  }

  // The kernel keeps the clone window (Kernel::offerFrame/shrinkWindow): its clone policy decides
  // whether this frame becomes a clone and which clone leaves with which measurements; the plugin
  // updates with the features seen in the clone that leaves.
  const PoseVarConstPtr clone_var = kernel.offerFrame(fs, max_clones_);
  const bool clone = clone_var != nullptr;
  double frame_time = t;
  if (clone) {
    // Observations are keyed by the clone's own time, which is what State::clone() looks up.
    frame_time = clone_var->time();
    ++stats_.clones;
  }
  for (const auto& o : obs) db_.observe(o.id, frame_time, o.uv, clone);

  // Features whose track ended in this frame: update with all their measurements, then forget.
  std::vector<long> lost = db_.lostBefore(frame_time);
  std::vector<Candidate> cands;
  cands.reserve(lost.size());
  for (long id : lost) cands.push_back({id, nullptr});

  const int left = kernel.shrinkWindow([&](const MarginalizationPlan& plan, const PoseVar&) {
    // Features seen in the clone about to leave: update with the plan's measurements (all when empty).
    std::unordered_set<long> already;
    for (const auto& c : cands) already.insert(c.id);
    std::vector<long> marg = db_.seenAt(plan.remove_time);
    const std::vector<double>* times = plan.measurement_times.empty() ? nullptr : &plan.measurement_times;
    for (long id : marg)
      if (!already.count(id)) cands.push_back({id, times});
    updateFeatures(cands, kernel);
    for (const auto& c : cands) {
      if (c.times == nullptr && db_.find(c.id) && db_.find(c.id)->last_seen < frame_time) {
        stats_.track_frames += db_.erase(c.id);
        ++stats_.tracks_ended;
      } else {
        db_.clearObservations(c.id);  // its information is used; it goes on with new measurements
      }
    }
    cands.clear();
    db_.removeCloneTime(plan.remove_time);
  });
  if (left == 0) {
    updateFeatures(cands, kernel);
    for (const auto& c : cands) {
      stats_.track_frames += db_.erase(c.id);
      ++stats_.tracks_ended;
    }
  }
  if (profile_stages_) {
    FrameStageTimes st;
    st.enhancer = enhancer_seconds_;
    stage_times_.push_back(st);
  }
  if (!save_tracks_dir_.empty()) saveTracks(obs, image, t);
  if (stats_.frames % 150 == 0 && kernel.logger().enabled(LogLevel::Debug)) {
    std::ostringstream m;
    m << "frames " << stats_.frames << ", clones " << s.clones().size() << ", features " << obs.size()
      << "; candidates " << stats_.candidates << ": too few obs " << stats_.too_few_observations << ", ill-conditioned "
      << stats_.ill_conditioned << ", depth " << stats_.depth_rejected << ", chi2 rejected " << stats_.chi2_rejected
      << ", accepted " << stats_.accepted << " in " << stats_.updates << " updates";
    kernel.logger().log(LogLevel::Debug, instanceName(), m.str());
  }
}

void VisualMsckf::updateFeatures(const std::vector<Candidate>& cands, Kernel& kernel) {
  if (cands.empty()) return;
  const State& s = kernel.state();
  Window w;
  w.ext = extrinsic();

  // Column layout: every clone of the window (time order), then the extrinsic when estimated.
  std::map<double, int> slot;
  // With filter.fej the clones keep their first estimates; the Jacobians are then constrained to
  // the unobservable directions there (linearizeWindow).
  for (const auto& [time, c] : s.clones()) {
    slot[time] = static_cast<int>(w.poses.size());
    w.poses.push_back({c->R_ItoG(), c->p()});
    w.fej_differs = w.fej_differs || c->fejQuat().coeffs() != c->quat().coeffs() || c->fejP() != c->p();
    w.vars.push_back(c);
  }
  if (w.poses.size() < 2) return;
  w.with_ext = ext_q_ && ext_p_;
  if (w.with_ext) {
    w.vars.push_back(ext_q_);
    w.vars.push_back(ext_p_);
  }
  w.P = s.marginalCovariance(w.vars);
  builder_->reset(w.poses, w.ext, w.with_ext, w.P);

  std::vector<RayObservation> rays;
  std::vector<SlotObservation> sobs;
  accepted_.clear();
  accepted_obs_.clear();
  for (const Candidate& c : cands) {
    const FeatureTrack* tr = db_.find(c.id);
    if (!tr) continue;
    ++stats_.candidates;
    sobs.clear();
    FeatureEstimate fe;
    fe.id = c.id;
    for (const auto& [time, uv] : tr->observations) {
      auto it = slot.find(time);
      if (it == slot.end()) continue;
      if (c.times && std::find(c.times->begin(), c.times->end(), time) == c.times->end()) continue;
      sobs.push_back({it->second, uv});
      fe.observations[time] = uv;
    }
    // A plan with fewer measurement clones (the keyframe plan uses two) lowers the minimum.
    int needed = min_observations_;
    if (c.times) needed = std::min<int>(needed, static_cast<int>(c.times->size()));
    if (static_cast<int>(sobs.size()) < std::max(2, needed)) {
      ++stats_.too_few_observations;
      continue;
    }
    raysAt(w.poses, w.ext, sobs, rays);
    const size_t anchor = Triangulator::nearestToAxis(rays);
    const TriangulationResult tri = triangulator_.triangulate(rays, anchor);
    if (!tri.ok()) {
      ++stats_.triangulation_failed;
      if (tri.status == TriangulationStatus::IllConditioned) ++stats_.ill_conditioned;
      if (tri.status == TriangulationStatus::DepthOutOfRange) ++stats_.depth_rejected;
      continue;
    }
    fe.p_G = tri.p_G;
    fe.anchor_time = std::next(fe.observations.begin(), static_cast<long>(anchor))->first;
    // Registered refiners (the DVL enhancer of §IV) may move the feature before its update.
    if (!kernel.featureRefiners().empty()) {
      const Clock::time_point r0 = Clock::now();
      for (FeatureRefiner* r : kernel.featureRefiners()) {
        if (r && r->refine(fe, s, kernel)) fe.refined = true;
      }
      enhancer_seconds_ += seconds(r0, Clock::now());
    }
    if (fe.refined) ++stats_.refined;
    if (!fe.p_G.allFinite()) {
      ++stats_.triangulation_failed;
      continue;
    }
    const FeatureVerdict v = builder_->addFeature(fe.p_G, sobs);
    switch (v) {
      case FeatureVerdict::Accepted:
        ++stats_.accepted;
        accepted_.push_back({accepted_obs_.size(), sobs.size(), fe.p_G, sobs[anchor].slot, fe.refined});
        accepted_obs_.insert(accepted_obs_.end(), sobs.begin(), sobs.end());
        break;
      case FeatureVerdict::RejectedChi2: ++stats_.chi2_rejected; break;
      case FeatureVerdict::RejectedProjection: ++stats_.projection_rejected; break;
      case FeatureVerdict::TooFewObservations: ++stats_.too_few_observations; break;
    }
  }
  if (builder_->features() == 0) return;
  if (!linearizeWindow(w.vars, w.fej_differs, s)) return;
  int rows = builder_->rows();
  if (max_iterations_ > 1) {
    // The kernel's update with H_i and r_i + H_i (x_i ⊟ x₀) is the iterated EKF's (iterate()).
    const Eigen::VectorXd delta = iterate(w, kernel, rows);
    lin_.residual().noalias() += lin_.H() * delta;
  }

  UpdateOptions uo;
  uo.gate = false;  // every feature passed its own chi-square test
  uo.who = instanceName();
  kernel.update(lin_, uo);
  ++stats_.updates;
  stats_.update_rows += rows;
}

void VisualMsckf::raysAt(const std::vector<ClonePose>& poses, const CameraExtrinsic& ext,
                         const std::vector<SlotObservation>& obs, std::vector<RayObservation>& rays) {
  rays.clear();
  for (const SlotObservation& o : obs) rays.push_back({cameraPose(poses[static_cast<size_t>(o.slot)], ext), o.uv});
}

Eigen::VectorXd VisualMsckf::iterate(const Window& w, const Kernel& kernel, int& rows) {
  const State& s = kernel.state();
  // Iterated update (Gauss-Newton on the window, the iterated EKF of Bell & Cathey 1993): the
  // Jacobians of Eq. 9-10 depend on the triangulated features, which depend on the clones'
  // relative poses.  When the update moves those by a sizeable part of the window's extent (the
  // first updates after a still start: a few centimetres of baseline that the IMU alone knows to
  // ±100 %), the Jacobians at the prior are wrong by as much, and the update lands overconfident
  // on a wrong scale.  So: take the step x₁ = x₀ ⊞ K r, re-triangulate the accepted features at
  // x₁ and relinearize there, until the step moves the window's geometry by less than
  // `iteration_tolerance` of its extent.  Returns x_i ⊟ x₀ on the window's columns, with lin_ at
  // x_i: the kernel's update with H_i and r_i + H_i (x_i ⊟ x₀) is then exactly the iterated EKF's
  // (x₀ ⊞ K_i (r_i + H_i (x_i ⊟ x₀)), P − K_i H_i P).
  const size_t n = w.poses.size();
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(builder_->cols());
  double extent = 0.0;  // largest distance of a clone from the window's centroid
  {
    Vec3 c = Vec3::Zero();
    for (const auto& q : w.poses) c += q.p_IinG;
    c /= static_cast<double>(n);
    for (const auto& q : w.poses) extent = std::max(extent, (q.p_IinG - c).norm());
  }
  double depth = 0.0;  // mean feature depth, which turns a rotation step into a parallax change
  for (const auto& f : accepted_)
    depth += pointInCamera(w.poses[static_cast<size_t>(f.anchor_slot)], w.ext, f.p_G0).z();
  depth /= static_cast<double>(accepted_.size());
  // Each iterate must lower the cost the iterations minimize, ‖x ⊟ x₀‖²_P⁻¹ + Σ ‖rₒ(x)‖² (the
  // prior and the features' reprojection errors); an iterate that does not, or loses features,
  // is undone and the update is made at the previous one (at worst the plain EKF update).
  double cost = builder_->residualSquaredNorm();
  Eigen::LDLT<Eigen::MatrixXd> P_ldlt;
  std::vector<ClonePose> poses = w.poses;
  std::vector<RayObservation> rays;
  std::vector<SlotObservation> sobs;
  for (int it = 1; it < max_iterations_; ++it) {
    const Eigen::VectorXd step = windowStep(w, delta, kernel);
    if (geometryChange(step - delta, n, extent, depth) < iteration_tolerance_) break;
    // x₀ ⊞ step, PoseVar's boxplus (R = R̂ Exp(δθ), p = p̂ + δp) on the prior's copies.
    for (size_t k = 0; k < n; ++k) {
      poses[k].R_ItoG = w.poses[k].R_ItoG * expSO3(step.segment<3>(6 * static_cast<int>(k)));
      poses[k].p_IinG = w.poses[k].p_IinG + step.segment<3>(6 * static_cast<int>(k) + 3);
    }
    CameraExtrinsic ext = w.ext;
    if (w.with_ext) {
      const int e = 6 * static_cast<int>(n);
      ext.R_CtoI = w.ext.R_CtoI * expSO3(step.segment<3>(e));
      ext.p_CinI = w.ext.p_CinI + step.segment<3>(e + 3);
    }
    builder_->reset(poses, ext, w.with_ext, w.P);
    for (const AcceptedFeature& f : accepted_) {
      // Unrefined features are re-triangulated at the iterate; a refined one (its depth is the
      // refiner's, not the baseline's) moves rigidly with its anchor camera.
      const CameraPose a0 = cameraPose(w.poses[static_cast<size_t>(f.anchor_slot)], w.ext);
      const CameraPose a1 = cameraPose(poses[static_cast<size_t>(f.anchor_slot)], ext);
      Vec3 p = a1.p_CinG + a1.R_CtoG * (a0.R_CtoG.transpose() * (f.p_G0 - a0.p_CinG));
      const auto first = accepted_obs_.begin() + static_cast<long>(f.first);
      sobs.assign(first, first + static_cast<long>(f.count));
      if (!f.refined) {
        raysAt(poses, ext, sobs, rays);
        const auto anchor = std::find_if(sobs.begin(), sobs.end(),
                                         [&](const SlotObservation& o) { return o.slot == f.anchor_slot; });
        const TriangulationResult tri = triangulator_.triangulate(rays, static_cast<size_t>(anchor - sobs.begin()));
        if (tri.ok()) p = tri.p_G;
      }
      if (builder_->addFeature(p, sobs, nullptr, /*gate=*/false) != FeatureVerdict::Accepted) break;
    }
    ++stats_.relinearizations;
    if (P_ldlt.rows() == 0) P_ldlt.compute(w.P);
    const double new_cost = builder_->residualSquaredNorm() + step.dot(P_ldlt.solve(step));
    if (builder_->features() != static_cast<int>(accepted_.size()) || !(new_cost < cost)) {
      ++stats_.iterations_undone;
      break;
    }
    // lin_ still holds the previous linearization until here (linearizeWindow leaves it alone
    // when nothing is left).
    if (!linearizeWindow(w.vars, w.fej_differs, s)) break;
    delta = step;
    cost = new_cost;
    rows = builder_->rows();
  }
  return delta;
}

bool VisualMsckf::linearizeWindow(const std::vector<VariableConstPtr>& vars, bool fej_differs, const State& s) {
  Eigen::MatrixXd H;
  Eigen::VectorXd r;
  builder_->compress(compression_, H, r);
  if (H.rows() == 0) return false;
  if (!H.allFinite() || !r.allFinite())
    throw RunError(s.time, instanceName() + ": the visual update is not finite (divergence guard)");
  // Each block of the compressed H bound to its variable: the clones in window order, then the
  // extrinsic (builder layout, msckf_update.hpp).
  lin_.reset(static_cast<int>(H.rows()));
  int col = 0;
  for (const VariableConstPtr& v : vars) {
    lin_.add(v, H.middleCols(col, v->size()));
    col += v->size();
  }
  lin_.residual() = r;
  lin_.noise().setIdentity();  // whitened rows (msckf_update.cpp)
  // FEJ for the camera is the observability constraint, not Jacobians at the first estimates: the
  // first estimates of two clones a frame apart can differ from their current relative pose by
  // half the baseline (slow VIO: 1-2 cm of a 3 cm baseline), and Jacobians there lose the parallax
  // the update is made of (case 8 on the transect: RMSE 0.73 -> 1.55 m, NEES 7.7 -> 302).  The
  // Jacobian at the current estimate, projected to annihilate global yaw and translation at the
  // first estimates (OC-EKF, Hesch et al. 2014), gains no information the kernel's FEJ transition
  // keeps unobservable, at the current estimate's accuracy (dvio/observability.hpp).
  if (fej_differs) constrainToUnobservable(lin_, s);
  return true;
}

Eigen::VectorXd VisualMsckf::windowStep(const Window& w, const Eigen::VectorXd& delta, const Kernel& kernel) {
  // The window's part of K (r + H δ): the kernel's preview of the update lin_ would make with the
  // residual of the iterate x₀ ⊞ δ (Kernel::previewUpdate, the update's own arithmetic on the
  // unchanged prior), so that each iterate is exactly the step the final update takes.
  r_prior_ = lin_.r();
  lin_.residual().noalias() += lin_.H() * delta;
  kernel.previewUpdate(lin_, preview_);
  lin_.residual() = r_prior_;
  if (!preview_.ok())
    throw RunError(kernel.state().time, instanceName() + ": the visual update's innovation covariance is not positive definite");
  Eigen::VectorXd step;
  preview_.on(w.vars, step);
  return step;
}

double VisualMsckf::geometryChange(const Eigen::VectorXd& d, size_t clones, double extent, double depth) {
  // How far a change d of the window's error moves its geometry, relative to its extent: the
  // spread of the clones' position changes (a common translation moves the features with it and
  // changes no Jacobian) plus the rotation changes as displacements at the features' depth.
  if (!(extent > 0.0)) return 0.0;
  Vec3 mp = Vec3::Zero(), mt = Vec3::Zero();
  for (size_t k = 0; k < clones; ++k) {
    mt += d.segment<3>(6 * static_cast<int>(k));
    mp += d.segment<3>(6 * static_cast<int>(k) + 3);
  }
  mt /= static_cast<double>(clones);
  mp /= static_cast<double>(clones);
  double worst = 0.0;
  for (size_t k = 0; k < clones; ++k) {
    const double dp = (d.segment<3>(6 * static_cast<int>(k) + 3) - mp).norm();
    const double dt = (d.segment<3>(6 * static_cast<int>(k)) - mt).norm();
    worst = std::max(worst, dp + depth * dt);
  }
  return worst / extent;
}

void VisualMsckf::saveTracks(const std::vector<FrameObservation>& obs, const cv::Mat* image, double t) {
  namespace fs = std::filesystem;
  if (!tracks_dir_ready_) {
    std::error_code ec;
    fs::create_directories(save_tracks_dir_, ec);
    if (ec || !fs::is_directory(save_tracks_dir_))
      throw InputError(key("save_tracks_dir") + ": cannot create the folder '" + save_tracks_dir_ + "'.");
    tracks_dir_ready_ = true;
  }
  std::vector<DrawnPoint> pts;
  pts.reserve(obs.size());
  for (const auto& o : obs) pts.push_back({o.px, o.prev_px, o.age});
  const cv::Size size = image && !image->empty() ? image->size() : cv::Size(meta_.camera.width, meta_.camera.height);
  char caption[96];
  std::snprintf(caption, sizeof caption, "t = %.3f s  features %zu", t, obs.size());
  const cv::Mat img = drawTracks(image ? *image : cv::Mat(), size, pts, caption);
  char name[64];
  std::snprintf(name, sizeof name, "tracks_%06ld.png", saved_frames_++);
  const std::string path = (fs::path(save_tracks_dir_) / name).string();
  if (!cv::imwrite(path, img))
    throw InputError(key("save_tracks_dir") + ": cannot write '" + path + "'.");
}

void VisualMsckf::summarize(Kernel& kernel) {
  // Tracks still alive count with their current length.
  long frames = stats_.track_frames, tracks = stats_.tracks_ended;
  for (const auto& [id, f] : db_.tracks()) {
    frames += f.frames_tracked;
    ++tracks;
  }
  report(kernel, "frames", static_cast<double>(stats_.frames));
  report(kernel, "features_per_frame",
         stats_.frames ? static_cast<double>(stats_.features_seen) / static_cast<double>(stats_.frames) : 0.0);
  report(kernel, "mean_track_length", tracks ? static_cast<double>(frames) / static_cast<double>(tracks) : 0.0);
  if (active_ == Input::Camera) {
    report(kernel, "inlier_ratio",
           stats_.fe_fb ? static_cast<double>(stats_.fe_inliers) / static_cast<double>(stats_.fe_fb) : 0.0);
    report(kernel, "track_survival",
           stats_.fe_previous ? static_cast<double>(stats_.fe_kept) / static_cast<double>(stats_.fe_previous) : 0.0);
  }
  report(kernel, "features_updated", static_cast<double>(stats_.accepted));
  report(kernel, "chi2_rejected", static_cast<double>(stats_.chi2_rejected));
  report(kernel, "triangulation_failed", static_cast<double>(stats_.triangulation_failed));
  report(kernel, "updates", static_cast<double>(stats_.updates));
  report(kernel, "relinearizations", static_cast<double>(stats_.relinearizations));
  report(kernel, "iterations_undone", static_cast<double>(stats_.iterations_undone));
  if (stats_.refined) report(kernel, "features_refined", static_cast<double>(stats_.refined));
  if (profile_stages_ && !stage_times_.empty()) {
    // Per-frame stage profile (ms): median, 95th percentile and mean over the frames.
    const std::pair<const char*, double FrameStageTimes::*> stages[] = {
        {"decode", &FrameStageTimes::decode}, {"clahe", &FrameStageTimes::clahe},
        {"pyramid", &FrameStageTimes::pyramid}, {"track", &FrameStageTimes::track},
        {"ransac", &FrameStageTimes::ransac}, {"detect", &FrameStageTimes::detect},
        {"update", &FrameStageTimes::update}, {"enhancer", &FrameStageTimes::enhancer},
        {"total", &FrameStageTimes::total}};
    std::vector<double> v(stage_times_.size());
    for (const auto& [name, field] : stages) {
      double sum = 0.0;
      for (size_t i = 0; i < v.size(); ++i) sum += v[i] = 1e3 * (stage_times_[i].*field);
      const std::string k = std::string("stage_") + name;
      report(kernel, k + "_mean_ms", sum / static_cast<double>(v.size()));
      report(kernel, k + "_median_ms", quantile(v, 0.5));
      report(kernel, k + "_p95_ms", quantile(v, 0.95));
    }
  }
}

}  // namespace dvio::visual
