// zero_velocity: zero-velocity updates while the vehicle stands still (sensor-update role, SDK
// only).  Facts after OpenVINS's zero-velocity updater (ov_msckf UpdaterZeroVelocity); the
// models and their derivation are in zero_velocity_model.hpp, the IMU test in dvio/standstill.hpp.
//
// At every measurement of its trigger streams (camera frames or feature tracks by default), with
// the state propagated to that time:
//  1. standstill: with a camera and enough tracked features, the rotation-compensated disparity
//     since the previous frame decides (a camera sees a constant velocity, which no IMU can, and
//     is not fooled by rotor vibration); otherwise the IMU window ending now must pass the
//     standstill test and the mean rate must be the gyro bias (no steady turn);
//  2. if still: the velocity update (chi-square gated through Kernel::update), and, when
//     `imu_update`, the IMU-measurement update over the IMU samples since the last one (disjoint
//     intervals, never a sample twice; separately gated: a hovering vehicle whose rates are not
//     its biases fails that gate alone).
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <string>
#include <vector>


#include "dvio/camera_frame.hpp"
#include "dvio/chi2.hpp"
#include "dvio/error.hpp"
#include "dvio/kernel.hpp"
#include "dvio/plugin.hpp"
#include "dvio/sensor_plugin.hpp"
#include "dvio/standstill.hpp"
#include "zero_velocity_model.hpp"

namespace {

using dvio::Mat3;
using dvio::Vec3;
namespace zv = dvio::zupt;

class ZeroVelocityPlugin final : public dvio::SensorPlugin {
 public:
  ZeroVelocityPlugin()
      : SensorPlugin({"zero_velocity", "1.0.0",
                      "zero-velocity updates while still: IMU standstill test and rotation-compensated feature "
                      "disparity, velocity and IMU-measurement updates through the chi-square gate",
                      {dvio::Role::SensorUpdate}}) {}

  void declare(dvio::ParamSchema& s) const override {
    s.add("streams", std::vector<std::string>{"camera", "features"},
          "streams whose measurements trigger a standstill check and update (camera/features also give disparity)");
    s.add("window", 1.0, "s", "IMU window of the standstill test, ending at the trigger");
    s.add("block", 0.2, "s", "standstill test: block length (vibration averages out inside a block)");
    s.add("percentile", 0.999, "", "standstill and disparity tests: quantile a still vehicle stays below");
    s.add("accel_allowance", 0.05, "m/s^2", "standstill test: slow specific-force change that still counts as still");
    s.add("force_sigma", 0.05, "m/s^2", "standstill test: accelerometer bias/scale allowance on |f| - g");
    s.add("sigma_v", 0.01, "m/s", "velocity of a still vehicle (vibration, flex): noise of the zero-velocity update");
    s.add("imu_update", true, "also update with the IMU readings a still vehicle produces (gyro bias, tilt, accel bias)");
    s.add("max_disparity", 0.5, "px", "rotation-compensated disparity that still counts as still (beyond pixel noise)");
    s.add("pixel_sigma", 0.0, "px", "track noise for the disparity test; 0: meta.yaml pixel_sigma");
    s.add("min_features", 15, "", "tracks needed for the disparity test; fewer: the IMU test decides");
    s.add("disparity_baseline", 0.5, "s",
          "disparity against the oldest frame this far back (a slow motion shows above the pixel noise)");
    s.add("max_corners", 150, "", "images: corners tracked for the disparity (own KLT, not the visual plugin's)");
    s.add("min_corner_distance", 12.0, "px", "images: minimum distance between corners");
    s.add("time_offset", 0.0, "s", "camera t_d (t_IMU = t_C + t_d) for camera/features; when not given, meta.yaml");
    // Physically sensible ranges (issue 17); values outside are file:line errors.
    s.range("window", 0.05, 60.0);
    s.range("block", 0.01, 20.0);
    s.range("percentile", 0.5, 0.999999);
    s.range("accel_allowance", 0.0, 10.0);
    s.range("force_sigma", 1e-5, 10.0);
    s.range("sigma_v", 1e-5, 1.0);
    s.range("max_disparity", 0.0, 100.0);
    s.range("pixel_sigma", 0.0, 100.0);
    s.range("min_features", 3.0, 10000.0);
    s.range("disparity_baseline", 0.01, 10.0);
    s.range("max_corners", 3.0, 10000.0);
    s.range("min_corner_distance", 1.0, 500.0);
    s.range("time_offset", -60.0, 60.0);
  }

  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    kernel_ = &k;
    const auto& meta = k.meta();
    streams_ = p.get<std::vector<std::string>>("streams");
    if (streams_.empty()) throw p.invalid("streams", "needs at least one stream to trigger the updates");
    window_ = p.positive("window");
    dvio::StandstillOptions so;
    so.block = p.positive("block");
    if (!(3.0 * so.block <= window_))
      throw p.invalid("block", "must fit 3 times into window (" + dvio::Params::show(window_) + " s), got " +
                                   dvio::Params::show(so.block));
    so.percentile = p.fraction("percentile");
    so.accel_allowance = p.nonNegative("accel_allowance");
    so.force_sigma = p.positive("force_sigma");
    so.gravity = k.gravity();
    so.gyro_noise = meta.imu_noise.gyro_noise;
    so.accel_noise = meta.imu_noise.accel_noise;
    standstill_ = dvio::StandstillTest(so);
    percentile_ = so.percentile;
    sigma_v_ = p.positive("sigma_v");
    imu_update_ = p.get<bool>("imu_update");
    max_disparity_ = p.nonNegative("max_disparity");
    pixel_sigma_ = p.nonNegative("pixel_sigma");
    if (pixel_sigma_ == 0.0) pixel_sigma_ = std::max(meta.pixel_sigma, 0.1);  // a noise-free dataset says 0
    min_features_ = p.atLeast("min_features", 3);
    disparity_baseline_ = p.positive("disparity_baseline");
    max_corners_ = p.atLeast("max_corners", min_features_);
    min_corner_distance_ = p.positive("min_corner_distance");
    time_offset_ = p.given("time_offset") ? p.finite("time_offset") : meta.time_offset_camera;
    R_CtoI_ = meta.imu_T_cam.R();
    camera_ = meta.camera;
    focal_ = 0.5 * (camera_.fx + camera_.fy);
    imu_rate_ = meta.imu_rate;
    gyro_noise_ = meta.imu_noise.gyro_noise;
    accel_noise_ = meta.imu_noise.accel_noise;
    for (const auto& s : streams_) k.subscribe(*this, s);
    window_buf_.reserve(static_cast<std::size_t>(window_ * imu_rate_ * 1.5) + 8);
  }

  double processingTime(const dvio::Measurement& m) const override {
    return isFrame(m) ? m.t + time_offset_ : m.t;
  }

  void onMeasurement(const dvio::Measurement& m, dvio::Kernel& k) override {
    const double t = k.state().time;
    ++triggers_;
    fetchImu(k, t);
    // ---- disparity (camera or tracks), rotation-compensated by the gyro since the last frame
    bool have_disparity = false, disparity_still = false;
    if (isFrame(m)) {
      const double t_ref = correspondences(m, t);
      // A camera with tracks but no reference frame half a baseline back yet: no decision (the
      // IMU cannot tell a constant velocity from standing).
      if (static_cast<int>(frames_.back().tracks.size()) >= min_features_ &&
          !(t_ref > -1e299 && t - t_ref >= 0.5 * disparity_baseline_))
        return;
      if (static_cast<int>(pairs_.size()) >= min_features_ && t_ref > -1e299) {
        const Mat3 R_C1toC2 = R_CtoI_.transpose() * rotationSince(k, t_ref, t).transpose() * R_CtoI_;
        const zv::DisparityStats d = zv::rotationCompensatedDisparity(pairs_, R_C1toC2, focal_, scratch_);
        if (d.count >= min_features_) {
          have_disparity = true;
          const double bound = zv::disparityBound(pixel_sigma_, max_disparity_, chi2OverDof(2 * d.count));
          disparity_still = d.mean_sq_px <= bound;
          last_disparity_ = std::sqrt(d.mean_sq_px);
        }
      }
      last_frame_t_ = t;
    }
    // ---- IMU standstill test over the window ending now
    const dvio::StandstillStats ss = standstill_(window_buf_.data(), window_buf_.size());
    const auto& s = k.state();
    const Mat3 P_bg = s.covariance().block<3, 3>(s.imu.bg->index(), s.imu.bg->index());
    bool rate_ok = ss.ok;
    if (ss.ok) {
      // No steady turn: the mean rate is the gyro bias within its uncertainty and the noise of the mean.
      const double q = chi2Quantile(1);
      for (int i = 0; i < 3; ++i) {
        const double tol = std::sqrt(q * (P_bg(i, i) + ss.rate_sigma * ss.rate_sigma));
        rate_ok = rate_ok && std::abs(ss.mean_rate(i) - s.imu.bg->value()(i)) <= tol;
      }
    }
    const bool imu_still = ss.still(k.gravity()) && rate_ok;
    const bool still = have_disparity ? disparity_still : imu_still;
    if (have_disparity) ++(disparity_still ? by_disparity_ : moving_by_disparity_);
    if (!still) {
      imu_since_ = t;  // the IMU-measurement form uses samples of a standstill only
      was_still_ = false;
      return;
    }
    ++still_;
    if (!was_still_) ++standstill_periods_;
    was_still_ = true;
    velocityUpdate(k);
    if (imu_update_) imuMeasurementUpdate(k, ss, t);
  }

 private:
  struct Frame {
    double t = 0.0;
    std::map<long, Eigen::Vector2d> tracks;
  };

  static bool isFrame(const dvio::Measurement& m) {
    return m.type == dvio::mtype::kCamera || m.type == dvio::mtype::kFeatures;
  }

  double chi2Quantile(int dof) {
    if (chi2_.percentile() != percentile_) chi2_ = dvio::Chi2Table(percentile_);
    return chi2_.quantile(dof);
  }
  double chi2OverDof(int dof) { return chi2Quantile(dof) / static_cast<double>(dof); }

  /// Keeps the IMU samples of the last `window` seconds.  The kernel offers interpolated readings
  /// (Kernel::imuAt); asked on the IMU's own grid (anchored at the initial state's time, an IMU
  /// sample) they are the samples themselves.
  void fetchImu(dvio::Kernel& k, double t) {
    const double dt = 1.0 / imu_rate_;
    if (grid0_ < -1e299) grid0_ = k.initialState() ? k.initialState()->t : t;
    const double t_from = t - window_;
    double next = grid_next_ > -1e299 ? grid_next_ : grid0_ + std::ceil((t_from - grid0_) / dt - 1e-9) * dt;
    if (next < t_from) next = grid0_ + std::ceil((t_from - grid0_) / dt - 1e-9) * dt;
    // Drop what left the window.
    std::size_t drop = 0;
    while (drop < window_buf_.size() && window_buf_[drop].t < t_from - 1e-9) ++drop;
    window_buf_.erase(window_buf_.begin(), window_buf_.begin() + static_cast<long>(drop));
    for (; next <= t + 1e-9; next += dt) {
      const dvio::ImuReading r = k.imuAt(next);
      if (window_buf_.size() == window_buf_.capacity()) window_buf_.erase(window_buf_.begin());
      window_buf_.push_back({next, r.w, r.a});
    }
    grid_next_ = next;
  }

  /// R_I2toI1: the rotation of the IMU from t1 to t2 from the bias-corrected gyro (midpoint steps
  /// at the IMU rate).
  Mat3 rotationSince(dvio::Kernel& k, double t1, double t2) const {
    const Vec3 bg = k.state().imu.bg->value();
    Mat3 R = Mat3::Identity();
    const double dt = 1.0 / imu_rate_;
    for (double a = t1; a < t2 - 1e-12; a += dt) {
      const double b = std::min(a + dt, t2);
      const dvio::ImuReading r = k.imuAt(0.5 * (a + b));
      R = R * dvio::expSO3((r.w - bg) * (b - a));
    }
    return R;
  }

  /// This frame's tracks (id -> normalized undistorted) matched to those of the reference frame:
  /// the oldest kept frame no older than `disparity_baseline` (a longer baseline than one frame
  /// makes a slow motion visible above the pixel noise).  Returns the reference frame's time
  /// (-1e300: none).
  double correspondences(const dvio::Measurement& m, double t) {
    pairs_.clear();
    Frame now;
    now.t = t;
    if (const auto* ff = dynamic_cast<const dvio::FeatureFrame*>(&m)) {
      for (const auto& o : ff->observations) now.tracks.emplace(o.id, Eigen::Vector2d(o.u, o.v));
    } else if (const auto* cf = dynamic_cast<const dvio::CameraFrame*>(&m)) {
      trackImage(*cf, now);
    }
    while (!frames_.empty() && frames_.front().t < t - disparity_baseline_ - 1e-9) frames_.pop_front();
    double t_ref = -1e300;
    if (!frames_.empty()) {
      const Frame& ref = frames_.front();
      t_ref = ref.t;
      for (const auto& [id, x] : now.tracks) {
        const auto it = ref.tracks.find(id);
        if (it != ref.tracks.end()) pairs_.push_back({it->second, x});
      }
    }
    frames_.push_back(std::move(now));
    return t_ref;
  }

  /// Own KLT tracking of corners (the visual plugin's front end is not reachable through the SDK):
  /// tracks keep their id from frame to frame; new corners are added when fewer than half remain.
  void trackImage(const dvio::CameraFrame& cf, Frame& now) {
    cv::Mat img = cf.image();
    if (img.empty()) return;
    if (img.channels() != 1) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
    std::vector<cv::Point2f> kept;
    std::vector<long> kept_ids;
    if (!prev_img_.empty() && !prev_pts_.empty() && prev_img_.size() == img.size()) {
      cv::calcOpticalFlowPyrLK(prev_img_, img, prev_pts_, pts_, status_, err_, cv::Size(21, 21), 3);
      for (std::size_t i = 0; i < pts_.size(); ++i) {
        const Eigen::Vector2d b(pts_[i].x, pts_[i].y);
        if (!status_[i] || !camera_.inImage(b, 1.0)) continue;
        kept.push_back(pts_[i]);
        kept_ids.push_back(prev_ids_[i]);
      }
    }
    if (static_cast<int>(kept.size()) < max_corners_ / 2) {
      std::vector<cv::Point2f> fresh;
      cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(255));
      for (const auto& p : kept) cv::circle(mask, p, static_cast<int>(min_corner_distance_), cv::Scalar(0), -1);
      cv::goodFeaturesToTrack(img, fresh, max_corners_ - static_cast<int>(kept.size()), 0.01, min_corner_distance_, mask);
      for (const auto& p : fresh) {
        kept.push_back(p);
        kept_ids.push_back(next_id_++);
      }
    }
    for (std::size_t i = 0; i < kept.size(); ++i)
      now.tracks.emplace(kept_ids[i], camera_.undistort(Eigen::Vector2d(kept[i].x, kept[i].y)));
    prev_pts_.swap(kept);
    prev_ids_.swap(kept_ids);
    prev_img_ = img;
  }

  void velocityUpdate(dvio::Kernel& k) {
    const auto& s = k.state();
    const zv::VelocityUpdate u = zv::velocityUpdate(s.imu.v->value());
    dvio::UpdateOptions opt;
    opt.who = instanceName() + ".velocity";
    opt.measurement = false;  // a hypothesis (the vehicle is still): never a gate recovery
    // Gated by the kernel (filter.chi2_percentile): a vehicle that is in fact moving, or whose
    // estimate has drifted, fails r^T (P_v + sigma_v^2 I)^-1 r <= chi2_3.
    lin_v_.reset(3);
    lin_v_.add(s.imu.v, u.H_v);
    lin_v_.residual() = u.r;
    lin_v_.noise() = Mat3::Identity() * sigma_v_ * sigma_v_;
    velocity_counts_.count(k.update(lin_v_, opt));
  }

  void imuMeasurementUpdate(dvio::Kernel& k, const dvio::StandstillStats& ss, double t) {
    // The IMU samples since the last update of a standstill (disjoint: independent updates).
    const double t0 = std::max(imu_since_, t - window_);
    imu_since_ = t;
    Vec3 mw = Vec3::Zero(), ma = Vec3::Zero();
    int n = 0;
    for (const auto& x : window_buf_)
      if (x.t > t0 + 1e-9 && x.t <= t + 1e-9) {
        mw += x.w;
        ma += x.a;
        ++n;
      }
    if (n < 2) return;
    mw /= n;
    ma /= n;
    const double T = n / imu_rate_;
    const auto& s = k.state();
    const zv::ImuUpdate u = zv::imuUpdate(mw, ma, s.imu.q->R(), s.imu.bg->value(), s.imu.ba->value(), k.gravity());
    // The attitude Jacobian at the first estimate (FEJ), the residual at the current estimate.
    const zv::ImuUpdate j = zv::imuUpdate(mw, ma, s.imu.q->fejR(), s.imu.bg->value(), s.imu.ba->value(), k.gravity());
    Eigen::Matrix<double, 6, 6> R = Eigen::Matrix<double, 6, 6>::Zero();
    const double vw = gyro_noise_ * gyro_noise_ / T + ss.gyro_vibration * ss.gyro_vibration / n;
    const double va = accel_noise_ * accel_noise_ / T + ss.accel_vibration * ss.accel_vibration / n;
    R.topLeftCorner<3, 3>() = Mat3::Identity() * std::max(vw, 1e-14);
    R.bottomRightCorner<3, 3>() = Mat3::Identity() * std::max(va, 1e-12);
    lin_imu_.reset(6);
    lin_imu_.add(s.imu.q, j.H_theta);
    lin_imu_.add(s.imu.bg, j.H_bg);
    lin_imu_.add(s.imu.ba, j.H_ba);
    lin_imu_.residual() = u.r;
    lin_imu_.noise() = R;
    dvio::UpdateOptions opt;
    opt.who = instanceName() + ".imu";
    opt.measurement = false;  // a hypothesis (the vehicle is still): never a gate recovery
    imu_counts_.count(k.update(lin_imu_, opt));
  }

  dvio::Kernel* kernel_ = nullptr;
  dvio::Linearization lin_v_, lin_imu_;
  std::vector<std::string> streams_;
  double window_ = 1.0, percentile_ = 0.999, sigma_v_ = 0.01, max_disparity_ = 0.5, pixel_sigma_ = 1.0;
  double min_corner_distance_ = 12.0, time_offset_ = 0.0, focal_ = 400.0, imu_rate_ = 100.0;
  double gyro_noise_ = 8e-5, accel_noise_ = 4.2e-4;
  int min_features_ = 15, max_corners_ = 150;
  bool imu_update_ = true, was_still_ = false;
  dvio::StandstillTest standstill_;
  Mat3 R_CtoI_ = Mat3::Identity();
  dvio::CameraModel camera_;
  dvio::Chi2Table chi2_;  ///< the SDK's one chi-square table
  // IMU window
  std::vector<dvio::ImuSample> window_buf_;
  double grid0_ = -1e300, grid_next_ = -1e300, imu_since_ = -1e300;
  // disparity
  double last_frame_t_ = -1e300, last_disparity_ = 0.0, disparity_baseline_ = 0.5;
  std::deque<Frame> frames_;
  std::vector<long> prev_ids_;
  long next_id_ = 0;
  std::vector<zv::Correspondence> pairs_;
  std::vector<double> scratch_;
  cv::Mat prev_img_;
  std::vector<cv::Point2f> prev_pts_, pts_;
  std::vector<unsigned char> status_;
  std::vector<float> err_;
  // statistics, reported by finish() in this order
  Counter triggers_{*this, "triggers"};
  Counter still_{*this, "still"};
  Counter standstill_periods_{*this, "standstill_periods"};
  Counter by_disparity_{*this, "still_by_disparity"};
  Counter moving_by_disparity_{*this, "moving_by_disparity"};
  // The two updates' gate verdicts (the triggers count the measurements).
  GateCounts velocity_counts_{*this, "velocity_updates", "velocity_rejected"};
  GateCounts imu_counts_{*this, "imu_updates", "imu_rejected"};
};

}  // namespace

DVIO_PLUGIN_EXPORT(ZeroVelocityPlugin)
