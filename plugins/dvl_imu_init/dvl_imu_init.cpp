// dvl_imu_init: the initializer of issue 4 (kernel role `initializer`, config
// `init: { type: dvl_imu_init, ... }`).  Roll, pitch and gyro bias from a static window, or from a
// moving start by the DVL-aided alignment (dvl_imu_init_core.hpp); initial velocity from the DVL
// rotated into G, reference pressure from the first pressure samples, yaw 0, position 0 (the
// global frame is defined by the initial pose, docs/conventions.md), covariance from parameters.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/chi2.hpp"
#include "dvio/log.hpp"
#include "dvio/error.hpp"
#include "dvio/kernel.hpp"
#include "dvio/param_geometry.hpp"
#include "dvio/plugin.hpp"
#include "dvio/sensor_plugin.hpp"
#include "dvio/standstill.hpp"
#include "dvl_imu_init_core.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;
namespace di = dvio::init;

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

using dvio::fmtNum;
std::string fmtVec(const Vec3& v, int prec = 4) {
  return "[" + fmtNum(v.x(), prec) + ", " + fmtNum(v.y(), prec) + ", " + fmtNum(v.z(), prec) + "]";
}

/// A time-sorted buffer that drops its oldest entries without reallocating (amortized: the dead
/// head is erased once it is half the storage).
template <class T>
class SlidingBuffer {
 public:
  void push(const T& x) { v_.push_back(x); }
  /// Drops entries with time < t.
  void dropBefore(double t) {
    while (head_ < v_.size() && v_[head_].t < t) ++head_;
    if (head_ > 64 && head_ * 2 > v_.size()) {
      v_.erase(v_.begin(), v_.begin() + static_cast<std::ptrdiff_t>(head_));
      head_ = 0;
    }
  }
  std::size_t size() const { return v_.size() - head_; }
  bool empty() const { return size() == 0; }
  const T* data() const { return v_.data() + head_; }
  const T& front() const { return v_[head_]; }
  const T& back() const { return v_.back(); }
  /// Index of the first entry with time >= t.
  std::size_t lowerBound(double t) const {
    const T* b = data();
    return static_cast<std::size_t>(std::lower_bound(b, b + size(), t, [](const T& s, double x) { return s.t < x; }) - b);
  }

 private:
  std::vector<T> v_;
  std::size_t head_ = 0;
};

class DvlImuInitPlugin final : public dvio::SensorPlugin, public dvio::Initializer {
 public:
  DvlImuInitPlugin()
      : SensorPlugin({"dvl_imu_init", "1.0.0",
                      "initializer: static or DVL-aided (moving start) alignment of roll, pitch and gyro bias; DVL "
                      "velocity, pressure reference",
                      {dvio::Role::Initializer}}) {}

  void declare(dvio::ParamSchema& s) const override {
    s.add("mode", "auto", "static: wait for a static window; dvl_aided: always the DVL-aided alignment; auto: by the motion test",
          {"auto", "static", "dvl_aided"});
    s.add("static_window", 2.0, "s", "window of the motion test and of the static alignment");
    s.add("dvl_window", 20.0, "s", "window of the DVL-aided alignment");
    s.add("min_dvl_samples", 12, "", "usable DVL samples the DVL-aided alignment needs in its window");
    s.add("static_block", 0.2, "s",
          "motion test: block length; block means average vibration out but keep vehicle motion (dvio/standstill.hpp)");
    s.add("static_percentile", 0.999, "",
          "motion test: per-axis quantile of the block scatter a still IMU stays below");
    s.add("static_accel_allowance", std::vector<double>{}, "m/s^2",
          "motion test: slow specific-force change that does not matter; empty: sigma_roll_pitch * g");
    s.add("static_dvl_speed", 0.1, "m/s", "motion test: largest |mean DVL velocity| of a static window");
    s.add("static_dvl_accel", 0.05, "m/s^2",
          "motion test: largest |slope of the DVL velocity| of a static window (or its 99% noise bound if larger)");
    s.add("static_velocity_sigma", 0.001, "m/s",
          "static alignment: how far the velocity may wander from constant (zero-velocity pseudo-observations)");
    s.add("gravity_tolerance", 0.02, "", "relative tolerance on |g| found by the alignment (sanity check)");
    s.add("dvl_sigma", std::vector<double>{}, "m/s", "DVL noise per axis for the fit; empty: meta.yaml dvl_velocity_sigma");
    s.add("dvl_max_speed", 5.0, "m/s", "a DVL component beyond this is a sentinel: sample skipped");
    s.add("bg_prior_sigma", 0.0, "rad/s",
          "DVL-aided: prior sigma of the gyro bias around zero (a turning vehicle's mean rate is its turn, not its "
          "bias); 0: sigma_bg, the IMU's turn-on bias");
    s.add("dvl_time_offset_search", "auto",
          "search the DVL-IMU time offset that best fits the DVL-aided alignment: auto (when neither the config's "
          "dvl_time_offset nor meta.yaml's time_offsets.dvl gives it), true, false",
          {"auto", "true", "false"});
    s.add("dvl_time_offset_span", 2.0, "s", "the search tries offsets within +- this of the given one");
    s.add("dvl_time_offset_step", 0.05, "s", "grid step of the search (refined by a parabola through the best)");
    s.add("fit_percentile", 0.999, "",
          "a DVL-aided fit whose chi-square exceeds this quantile does not hold (the model or the noise is wrong): "
          "it is not used and the next window is tried");
    s.add("R_DtoI", std::vector<double>{}, "", "DVL-to-IMU rotation as quaternion x,y,z,w; empty: meta.yaml imu_T_dvl");
    s.add("p_ID", std::vector<double>{}, "m", "DVL origin in the IMU frame; empty: meta.yaml imu_T_dvl");
    s.add("dvl_time_offset", 0.0, "s",
          "DVL t_d (t_IMU = t_DVL + t_d); when not given, meta.yaml time_offsets.dvl (or the search's result). "
          "dvl_velocity starts from the offset the initializer used unless its own time_offset is given");
    s.add("pressure_time_offset", 0.0, "s", "pressure t_d; when not given, meta.yaml time_offsets.pressure");
    s.add("sigma_roll_pitch", 0.005, "rad", "initial sigma of roll and pitch");
    s.add("sigma_yaw", 0.001, "rad", "initial sigma of yaw (0 by definition of G)");
    s.add("sigma_p", 0.001, "m", "initial sigma of the position (0 by definition of G)");
    s.add("sigma_v", 0.05, "m/s", "initial sigma of the velocity (each axis)");
    s.add("sigma_bg", 5e-4, "rad/s",
          "initial sigma of the gyro bias; when not given, the IMU's turn-on bias (imu.gyro_bias or meta.yaml "
          "noise.gyro_bias), else this default");
    s.add("sigma_ba", 0.02, "m/s^2",
          "initial sigma of the accelerometer bias; when not given, imu.accel_bias or meta.yaml noise.accel_bias, "
          "else this default");
    s.add("correlate_tilt_accel_bias", true,
          "initial covariance carries the tilt error an accelerometer bias causes (d theta = [up]x b_a / g)");
    // Physically sensible ranges (issue 17); values outside are file:line errors.
    s.range("static_window", 0.1, 60.0);
    s.range("dvl_window", 1.0, 600.0);
    s.range("min_dvl_samples", 4.0, 1e5);
    s.range("static_block", 0.01, 20.0);
    s.range("static_percentile", 0.5, 0.999999);
    s.range("static_accel_allowance", 0.0, 10.0);
    s.range("static_dvl_speed", 0.0001, 5.0);
    s.range("static_dvl_accel", 0.0001, 10.0);
    s.range("static_velocity_sigma", 1e-6, 1.0);
    s.range("gravity_tolerance", 0.0001, 0.5);
    s.range("dvl_sigma", 1e-5, 10.0);
    s.range("dvl_max_speed", 0.01, 100.0);
    s.range("bg_prior_sigma", 0.0, 1.0);
    s.range("dvl_time_offset_span", 0.0, 30.0);
    s.range("dvl_time_offset_step", 0.001, 1.0);
    s.range("fit_percentile", 0.5, 1.0 - 1e-12);
    s.range("R_DtoI", -1.0, 1.0);
    s.range("p_ID", -100.0, 100.0);
    s.range("dvl_time_offset", -60.0, 60.0);
    s.range("pressure_time_offset", -60.0, 60.0);
    s.range("sigma_roll_pitch", 1e-6, 3.2);
    s.range("sigma_yaw", 1e-9, 3.2);
    s.range("sigma_p", 1e-9, 1000.0);
    s.range("sigma_v", 1e-6, 10.0);
    s.range("sigma_bg", 1e-8, 1.0);
    s.range("sigma_ba", 1e-7, 10.0);
  }

  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    // Every rejected value names the file, line and key (Params::invalid and its checks).
    kernel_ = &k;
    const auto& meta = k.meta();
    const std::string mode = p.get<std::string>("mode");
    mode_ = mode == "static" ? Mode::Static : mode == "dvl_aided" ? Mode::DvlAided : Mode::Auto;
    static_window_ = p.positive("static_window");
    dvl_window_ = p.positive("dvl_window");
    min_dvl_ = p.get<int>("min_dvl_samples");
    if (min_dvl_ < 4)
      throw p.invalid("min_dvl_samples",
                      "must be at least 4, the DVL-aided fit has 9 unknowns (got " + std::to_string(min_dvl_) + ")");
    dvio::StandstillOptions so;
    so.block = p.positive("static_block");
    so.percentile = p.get<double>("static_percentile");
    if (!(so.percentile > 0.5 && so.percentile < 1.0))
      throw p.invalid("static_percentile", "must be between 0.5 and 1 (got " + fmtNum(so.percentile, 4) + ")");
    if (!(3.0 * so.block <= static_window_))
      throw p.invalid("static_block", "must fit 3 times into static_window (" + fmtNum(static_window_, 2) + " s), got " +
                                          fmtNum(so.block, 3) + " s");
    static_dvl_speed_ = p.positive("static_dvl_speed");
    static_dvl_accel_ = p.positive("static_dvl_accel");
    rho_g_ = meta.water_density * meta.gravity;
    gravity_tol_ = p.positive("gravity_tolerance");
    static_velocity_sigma_ = p.positive("static_velocity_sigma");
    dvl_max_speed_ = p.positive("dvl_max_speed");
    gravity_ = k.gravity();
    gyro_noise_ = meta.imu_noise.gyro_noise;

    const auto ds = p.get<std::vector<double>>("dvl_sigma");
    if (ds.empty()) {
      // A noise-free dataset declares 0: the fit's weights only need a positive scale.
      opt_.dvl_sigma = Vec3::Constant(std::max(meta.dvl_velocity_sigma, 1e-3));
    } else {
      if (ds.size() != 3)
        throw p.invalid("dvl_sigma", "needs 3 positive numbers (m/s) or an empty list, but has " +
                                         std::to_string(ds.size()));
      p.positiveList("dvl_sigma");
      opt_.dvl_sigma = Vec3(ds[0], ds[1], ds[2]);
    }
    bg_prior_sigma_ = p.nonNegative("bg_prior_sigma");
    const std::string search = p.get<std::string>("dvl_time_offset_search");
    dvl_td_given_ = p.given("dvl_time_offset") || meta.given.count("time_offsets.dvl") > 0;
    search_td_ = search == "true" || (search == "auto" && !dvl_td_given_);
    td_span_ = p.nonNegative("dvl_time_offset_span");
    td_step_ = p.positive("dvl_time_offset_step");
    fit_chi2_ = dvio::Chi2Table(p.get<double>("fit_percentile"));

    opt_.R_DtoI = dvio::quaternionParam(p, "R_DtoI", meta.imu_T_dvl.q).normalized().toRotationMatrix();
    opt_.p_ID = dvio::vec3Param(p, "p_ID", meta.imu_T_dvl.p, "m");
    dvl_td_ = p.given("dvl_time_offset") ? p.finite("dvl_time_offset") : meta.time_offset_dvl;
    pressure_td_ = p.given("pressure_time_offset") ? p.finite("pressure_time_offset") : meta.time_offset_pressure;

    sig_rp_ = p.positive("sigma_roll_pitch");
    sig_yaw_ = p.positive("sigma_yaw");
    sig_p_ = p.positive("sigma_p");
    sig_v_ = p.positive("sigma_v");
    // The IMU's own turn-on bias where the config does not set the initial sigma: a fibre-optic
    // unit's 1e-7 rad/s and a MEMS unit's 1e-2 differ by five orders (docs/config.md).
    sig_bg_ = p.given("sigma_bg") || !(meta.imu_gyro_bias > 0.0) ? p.positive("sigma_bg") : meta.imu_gyro_bias;
    sig_ba_ = p.given("sigma_ba") || !(meta.imu_accel_bias > 0.0) ? p.positive("sigma_ba") : meta.imu_accel_bias;
    bias_figure_given_ = p.given("sigma_bg") || p.given("bg_prior_sigma") || meta.imu_gyro_bias > 0.0;
    sig_bg_from_ = p.given("sigma_bg")            ? "config init.sigma_bg"
                   : meta.imu_gyro_bias > 0.0 ? "the IMU's turn-on bias, imu.gyro_bias"
                                              : "init.sigma_bg's default; give the IMU's turn-on bias as imu.gyro_bias";
    correlate_ = p.get<bool>("correlate_tilt_accel_bias");
    // The static test (dvio/standstill.hpp) scales with this IMU's noise figures (the run's, as
    // the kernel resolved them: config imu: or meta.yaml noise:) and with the vibration it
    // measures; what it tolerates beyond them is what the initial covariance admits anyway.
    const auto al = p.get<std::vector<double>>("static_accel_allowance");
    if (al.size() > 1) throw p.invalid("static_accel_allowance", "needs one number (m/s^2) or an empty list");
    if (al.size() == 1) p.positiveList("static_accel_allowance");
    so.accel_allowance = al.empty() ? sig_rp_ * k.gravity() : al[0];
    so.force_sigma = sig_ba_;
    // The static alignment takes the window's mean rate as the gyro bias: a rate that changes by
    // more than the bias prior admits is motion (a roll or pitch starting, a turn slowing down).
    so.rate_allowance = sig_bg_;
    so.gravity = k.gravity();
    so.gyro_noise = meta.imu_noise.gyro_noise;
    so.accel_noise = meta.imu_noise.accel_noise;
    standstill_ = dvio::StandstillTest(so);

    k.subscribe(*this, dvio::mtype::kDvl);
    k.subscribe(*this, dvio::mtype::kPressure);
  }

  dvio::Initializer* asInitializer() override { return this; }

  void addImu(const dvio::ImuSample& s) override {
    imu_.push(s);
    const double keep = std::max(static_window_, alignmentWindow()) + std::abs(dvl_td_) + td_span_ + 1.0;
    imu_.dropBefore(s.t - keep);
    dvl_.dropBefore(s.t - keep);
    pressure_.dropBefore(s.t - keep);
  }

  void onMeasurement(const dvio::Measurement& m, dvio::Kernel&) override {
    if (m.type == dvio::mtype::kDvl) {
      const auto& d = as<dvio::DvlVelocity>(m);
      // Kept on the DVL's own clock: the offset is applied when a window is solved (it may be searched).
      if (dvio::init::DvlSampleI s{d.t, d.v}; d.valid && d.v.allFinite() && d.v.cwiseAbs().maxCoeff() <= dvl_max_speed_) {
        dvl_.push(s);
        ++dvl_new_;
        ++dvl_seen_;
      }
    } else if (m.type == dvio::mtype::kPressure) {
      const auto& pr = as<dvio::PressureReading>(m);
      if (std::isfinite(pr.pascal) && pr.pascal > 0.0) pressure_.push({pr.t + pressure_td_, pr.pascal});
    }
  }

  std::optional<dvio::InitialState> tryInitialize() override {
    if (imu_.size() < 3) return std::nullopt;
    const double t_end = imu_.back().t;
    // ---- motion test over the latest static window
    if (t_end - imu_.front().t < static_window_) return std::nullopt;
    const std::size_t i0 = imu_.lowerBound(t_end - static_window_);
    const std::size_t n_static = imu_.size() - i0;
    const std::size_t j0 = dvl_.lowerBound(t_end - static_window_);
    const di::MotionStats ms =
        di::motionStats(imu_.data() + i0, n_static, dvl_.data() + j0, dvl_.size() - j0, opt_.dvl_sigma.maxCoeff());
    ss_ = standstill_(imu_.data() + i0, n_static);
    const bool moving = !ss_.still(gravity_) || (ms.dvl_count > 0 && ms.dvl_speed > static_dvl_speed_) ||
                        ms.dvl_accel > std::max(static_dvl_accel_, ms.dvl_accel_noise);
    last_ms_ = ms;

    if (!moving && mode_ != Mode::DvlAided) return initStatic(i0, ms);
    // No DVL sample in a whole static window: there is no DVL (in the data, or in this case's
    // sensors), and the initializer does not wait for one.
    const bool no_dvl = dvl_seen_ == 0;
    if (mode_ == Mode::Static || (mode_ == Mode::Auto && no_dvl)) {
      if (!warned_) {
        warned_ = true;
        log(dvio::LogLevel::Warn, std::string(mode_ == Mode::Static ? "mode static" : "no DVL samples") +
                                      ": cannot start until a window is static; this one is not (" + motionText(ms) +
                                      "). " + whatToSet());
      }
      return std::nullopt;
    }
    if (moving && mode_ == Mode::Auto && !warned_) {
      warned_ = true;
      log(dvio::LogLevel::Info, "moving start (" + motionText(ms) + "): waiting for a " + fmtNum(dvl_window_, 1) +
                                    " s window for the DVL-aided alignment");
    }
    // ---- DVL-aided alignment, attempted whenever a new DVL sample arrived and the window is full.
    // The window is dvl_window seconds or, for a slow DVL, long enough for min_dvl_samples of its
    // periods plus the time-offset search's margin on both sides (in the DVL's own periods).
    const double window = alignmentWindow();
    if (t_end - imu_.front().t < window || dvl_new_ == 0) return std::nullopt;
    dvl_new_ = 0;
    const std::size_t k0 = imu_.lowerBound(t_end - window);
    return initDvlAided(k0, ms);
  }

 private:
  /// finish(): a start that never happened, and why.
  void summarize(dvio::Kernel& k) override {
    if (!done_)
      SensorPlugin::log(k, dvio::LogLevel::Warn,
                        "never initialized: no window was static" +
                            std::string(dvl_seen_ == 0 ? " and there is no DVL for the DVL-aided alignment"
                                                       : " and no DVL-aided alignment succeeded") +
                            " (last window: " + motionText(last_ms_) + "). " + whatToSet());
  }

  enum class Mode { Auto, Static, DvlAided };

  std::optional<dvio::InitialState> initStatic(std::size_t i0, const di::MotionStats& ms) {
    const std::size_t n = imu_.size() - i0;
    const dvio::ImuSample* imu = imu_.data() + i0;
    const di::StaticAlignment mean = di::staticAlignment(imu, n);
    if (std::abs(mean.specific_force_norm - gravity_) > gravity_tol_ * gravity_)
      log(dvio::LogLevel::Warn, "static window: |mean specific force| " + fmtNum(mean.specific_force_norm, 4) +
                                    " m/s^2 differs from g = " + fmtNum(gravity_, 4) + " (accelerometer scale?)");
    // Gyro-compensated: a hovering vehicle still rolls and pitches a little (dvl_imu_init_core.hpp).
    di::DvlAidedOptions o = opt_;
    o.bg_prior = mean.mean_w;
    o.hold_rate = mean.mean_w;
    o.bg_prior_sigma = 1e-2;  // weak, around the mean rate: a still vehicle's mean rate is its bias
    o.bg_hold_sigma = meanRateSigma(imu[n - 1].t - imu[0].t);
    // In a static window nothing sees the heading: the bias about the vertical is the mean rate.
    o.up_hint = mean.up_I;
    o.bg_prior_sigma_vertical = o.bg_hold_sigma;
    const di::DvlAidedAlignment a =
        di::gyroCompensatedStaticAlignment(solver_, imu, n, static_velocity_sigma_, o, zv_scratch_);
    const bool ok = a.ok && std::abs(a.g0.norm() - gravity_) <= gravity_tol_ * gravity_;
    const Mat3 R = ok ? a.R_ItoG_end : mean.R_ItoG;
    const Vec3 bg = ok ? a.bg : mean.bg;
    const Vec3 up = ok ? a.up_end : mean.up_I;
    const double t0 = imu[0].t, t = imu[n - 1].t;
    // Velocity of a (nearly) still vehicle: the mean DVL velocity through Eq. 5 inverted,
    // v_I = R_DtoI v_D − ω × p_ID with the mean bias-corrected rate.
    Vec3 v_I = Vec3::Zero();
    const std::size_t j0 = dvl_.lowerBound(t0);
    if (dvl_.size() > j0) {
      Vec3 mv = Vec3::Zero();
      for (std::size_t j = j0; j < dvl_.size(); ++j) mv += dvl_.data()[j].v;
      mv /= static_cast<double>(dvl_.size() - j0);
      v_I = opt_.R_DtoI * mv - (mean.mean_w - bg).cross(opt_.p_ID);
    }
    dvio::InitialState s = make(t, R, R * v_I, bg, up, "static");
    addPressureReference(s, t0, t, false);
    addImuScatter(s, t0, t);
    addTimeOffset(s, dvl_td_);
    if (kernel_ != nullptr)
      kernel_->setupNote(*this, "alignment: static over " + fmtNum(t0, 2) + " - " + fmtNum(t, 2) + " s (" +
                                    (ok ? "gyro-compensated" : "mean") + "; " + motionText(ms) + "): " +
                                    attitudeText(s));
    log(dvio::LogLevel::Info, "initialized at t = " + fmtNum(t) + " s by the static method (window " + fmtNum(t0) +
                                  " - " + fmtNum(t) + " s" + (ok ? ", gyro-compensated" : ", mean") + "; " +
                                  motionText(ms) + "): " + attitudeText(s));
    return s;
  }

  /// The DVL's period from its samples (median interval), 1/4 s before it has three.
  double dvlPeriod() const {
    const std::size_t n = dvl_.size();
    if (n < 3) return 0.25;
    std::vector<double> dt;
    const dvio::init::DvlSampleI* d = dvl_.data();
    for (std::size_t j = n > 33 ? n - 33 : 0; j + 1 < n; ++j) dt.push_back(d[j + 1].t - d[j].t);
    std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
    return std::max(dt[dt.size() / 2], 1e-3);
  }
  double alignmentWindow() const {
    const double margin = search_td_ ? 2.0 * td_span_ : 0.0;
    return std::max(dvl_window_, (min_dvl_ + 1) * dvlPeriod() + margin);
  }

  /// The DVL samples whose offset time t + t_d falls in [t0, t1], shifted onto the IMU clock.
  std::vector<di::DvlSampleI> shiftedDvl(double td, double t0, double t1) const {
    std::vector<di::DvlSampleI> out;
    const di::DvlSampleI* d = dvl_.data();
    for (std::size_t j = dvl_.lowerBound(t0 - td); j < dvl_.size() && d[j].t + td <= t1; ++j)
      out.push_back({d[j].t + td, d[j].v});
    return out;
  }

  /// The DVL-IMU time offset for this window: the search's (over the whole span the first time,
  /// around the last result after that) or the given one.
  void findTimeOffset(const dvio::ImuSample* imu, std::size_t n) {
    if (!search_td_) return;
    const double t0 = imu[0].t, t1 = imu[n - 1].t;
    const double center = searched_ ? td_found_.t_d : dvl_td_;
    const double span = searched_ ? std::min(td_span_, 5.0 * td_step_) : td_span_;
    const std::vector<di::DvlSampleI> raw = shiftedDvl(0.0, t0 - center - span, t1 - center + span);
    const di::TimeOffsetSearch r =
        di::searchTimeOffset(solver_, imu, n, raw.data(), raw.size(), opt_, center, span, td_step_, td_scratch_);
    if (!r.ok) return;
    if (!searched_) td_first_ = r;
    td_found_ = r;
    searched_ = true;
  }

  std::optional<dvio::InitialState> initDvlAided(std::size_t k0, const di::MotionStats& ms) {
    const std::size_t n = imu_.size() - k0;
    const dvio::ImuSample* imu = imu_.data() + k0;
    // Prior of the gyro bias: zero with the IMU's turn-on bias as its sigma.  The window's mean
    // rate is a turning vehicle's turn (1 deg/s is 0.017 rad/s, a fibre-optic gyro's bias is below
    // 1e-6): centring the prior there puts the turn into the bias and the heading runs away.
    opt_.bg_prior.setZero();
    opt_.bg_prior_sigma = bg_prior_sigma_ > 0.0 ? bg_prior_sigma_ : sig_bg_;
    // A vehicle that held its attitude on average (the mean rate is consistent with the fit under
    // that prior) has its mean rate for bias, about the vertical too (DvlAidedOptions::hold_rate).
    Vec3 mw = Vec3::Zero();
    for (std::size_t i = 0; i < n; ++i) mw += imu[i].w;
    opt_.hold_rate = mw / static_cast<double>(n);
    opt_.bg_hold_sigma = meanRateSigma(imu[n - 1].t - imu[0].t);
    findTimeOffset(imu, n);
    const double td = searched_ ? td_found_.t_d : dvl_td_;
    const double t0 = imu[0].t, t = imu[n - 1].t;
    const std::vector<di::DvlSampleI> dvl = shiftedDvl(td, t0, t);
    if (static_cast<int>(dvl.size()) < min_dvl_) return std::nullopt;
    di::DvlAidedAlignment a = solver_.solve(imu, n, dvl.data(), dvl.size(), opt_);
    if (a.ok && !a.attitude_held && !bias_figure_given_) a = refitWithEmpiricalVerticalPrior(a, imu, n, dvl);
    const double gn = a.g0.norm();
    if (!a.ok || std::abs(gn - gravity_) > gravity_tol_ * gravity_) {
      log(dvio::LogLevel::Debug, "DVL-aided alignment rejected at t = " + fmtNum(t) + " s: |g| " + fmtNum(gn, 4) +
                                     " m/s^2 (expected " + fmtNum(gravity_, 4) + "), " + std::to_string(a.dvl_used) +
                                     " DVL samples; retrying");
      return std::nullopt;
    }
    // The fit's chi-square against its quantile: (A) with these noise figures does not describe
    // this window (a wrong offset, extrinsic or DVL sigma, a DVL outlier): not used, next window.
    const int dof = std::max(3 * a.dvl_used - 9, 1);
    const double limit = fit_chi2_.quantile(dof) / dof;
    const bool holds = a.chi2_per_dof <= limit;
    if (!holds) {
      if (first_reject_t_ < 0.0) {
        first_reject_t_ = t;
        log(dvio::LogLevel::Warn, "DVL-aided fit at t = " + fmtNum(t) + " s does not hold: chi2/dof " +
                                      fmtNum(a.chi2_per_dof, 2) + " above its " + fmtNum(limit, 2) + " (" +
                                      fmtNum(100.0 * fit_chi2_.percentile(), 1) +
                                      " % quantile) with the DVL time offset " + fmtNum(td, 3) +
                                      " s; trying the next windows");
      }
      if (!best_ || a.chi2_per_dof < best_chi2_) {
        best_chi2_ = a.chi2_per_dof;
        best_ = a;
        best_k0_t_ = t0;
        best_td_ = td;
      }
      // One more window length of fits that do not hold: the best of them is used, and said.
      if (t - first_reject_t_ < alignmentWindow()) return std::nullopt;
      doubtful_ = fmtNum(t - first_reject_t_, 1) + " s of DVL-aided fits did not hold (best chi2/dof " +
                  fmtNum(best_chi2_, 2) + ", limit " + fmtNum(limit, 2) +
                  "): the alignment is doubtful; check the DVL's noise figure (noise.dvl_velocity_sigma), its "
                  "extrinsic and time offset";
      return finishDvlAided(*best_, best_k0_t_, t, best_td_, ms);
    }
    return finishDvlAided(a, t0, t, td, ms);
  }

  /// Without the IMU's turn-on bias figure, the bias about the vertical (which a turning
  /// vehicle's window cannot separate from its turn) gets its prior from the two components the
  /// window does see: one unit's three gyros share a technology, so the horizontal estimates (and
  /// their uncertainty) tell its bias level, a fibre-optic unit's 1e-6 rad/s or a MEMS unit's 1e-3.
  /// The vertical sigma is twice their per-axis rms (two samples estimate a spread poorly), at most
  /// the isotropic prior's and at least a tenth of the gyro noise over the window.
  di::DvlAidedAlignment refitWithEmpiricalVerticalPrior(const di::DvlAidedAlignment& a, const dvio::ImuSample* imu,
                                                        std::size_t n, const std::vector<di::DvlSampleI>& dvl) {
    const Vec3 up = (-a.g0).normalized();  // the vertical in I0 (the IMU at the window start)
    const Mat3 Ph = Mat3::Identity() - up * up.transpose();
    const Vec3 bh = Ph * a.bg;
    const double level = std::sqrt(0.5 * (bh.squaredNorm() + (Ph * a.bg_cov * Ph).trace()));
    const double floor = 0.1 * gyro_noise_ / std::sqrt(std::max(imu[n - 1].t - imu[0].t, 1.0));
    const double sigma_v = std::clamp(2.0 * level, floor, opt_.bg_prior_sigma);
    empirical_vertical_sigma_ = sigma_v;
    if (!(sigma_v < opt_.bg_prior_sigma)) return a;
    di::DvlAidedOptions o = opt_;
    o.up_hint = up;
    o.bg_prior_sigma_vertical = sigma_v;
    const di::DvlAidedAlignment b = solver_.solve(imu, n, dvl.data(), dvl.size(), o);
    return b.ok ? b : a;
  }

  std::optional<dvio::InitialState> finishDvlAided(const di::DvlAidedAlignment& a, double t0, double t, double td,
                                                   const di::MotionStats& ms) {
    const Mat3 R = a.R_ItoG_end;
    // The fit's bias covariance, its unobserved directions (about the vertical, when the vehicle
    // turned) capped at twice sigma_bg: there the prior is still a fair guess.
    const Eigen::SelfAdjointEigenSolver<Mat3> es(a.bg_cov);
    const Vec3 lam = es.eigenvalues().cwiseMin(4.0 * sig_bg_ * sig_bg_).cwiseMax(0.0);
    const Mat3 bg_cov = es.eigenvectors() * lam.asDiagonal() * es.eigenvectors().transpose();
    // The fit's bias covariance already holds the prior: it replaces the configured sigma.
    dvio::InitialState s = make(t, R, R * a.v_I_end, a.bg, a.up_end, "dvl-aided", bg_cov, true);
    // Pressure samples of the last static_window only: the integrated height drifts with the fit's
    // velocity error, which matters over seconds, not over the whole window.
    addPressureReference(s, std::max(t0, t - static_window_), t, true);
    addImuScatter(s, t0, t);
    addTimeOffset(s, td);
    const double gn = a.g0.norm();
    const std::string fit = std::to_string(a.dvl_used) + " DVL samples, |g| " + fmtNum(gn, 4) + " m/s^2, fit chi2/dof " +
                            fmtNum(a.chi2_per_dof, 2);
    log(dvio::LogLevel::Info, "initialized at t = " + fmtNum(t) + " s by the DVL-aided method (window " + fmtNum(t0) +
                                  " - " + fmtNum(t) + " s, " + fit + "; " + motionText(ms) + "): " + attitudeText(s));
    if (kernel_ != nullptr) {
      kernel_->setupNote(*this, "alignment: DVL-aided (moving start: " + motionText(ms) + ") over " + fmtNum(t0, 2) +
                                    " - " + fmtNum(t, 2) + " s, " + fit + ": " + attitudeText(s) + "; gyro-bias prior 0 +- " +
                                    fmtNum(opt_.bg_prior_sigma, 6) + " rad/s (" + sig_bg_from_ + ")" +
                                    (empirical_vertical_sigma_ > 0.0 && empirical_vertical_sigma_ < opt_.bg_prior_sigma
                                         ? ", about the vertical +- " + fmtNum(empirical_vertical_sigma_, 6) +
                                               " rad/s from the horizontal components' level (no imu.gyro_bias given)"
                                         : std::string()));
      report(*kernel_, "fit_chi2_per_dof", a.chi2_per_dof);
      if (!doubtful_.empty()) kernel_->summaryWarning(*this, doubtful_);
    }
    return s;
  }

  /// The DVL time offset the alignment used, for dvl_velocity (InitialState::references
  /// "time_offset.dvl", and its sigma when it was searched), and what the summary says of it.
  void addTimeOffset(dvio::InitialState& s, double td) {
    s.references["time_offset.dvl"] = td;
    if (kernel_ == nullptr) return;
    report(*kernel_, "dvl_time_offset_s", td);
    if (!searched_) {
      kernel_->setupNote(*this, "DVL time offset " + fmtNum(td, 3) + " s (" +
                                    (dvl_td_given_ ? std::string("given: init.dvl_time_offset or meta.yaml time_offsets.dvl")
                                                   : std::string("default; not searched")) + ")");
      return;
    }
    s.references["time_offset_sigma.dvl"] = td_found_.sigma;
    report(*kernel_, "dvl_time_offset_sigma_s", td_found_.sigma);
    kernel_->setupNote(
        *this, "DVL time offset " + fmtNum(td, 3) + " +- " + fmtNum(td_found_.sigma, 3) + " s (searched " +
                   fmtNum(dvl_td_ - td_span_, 2) + " .. " + fmtNum(dvl_td_ + td_span_, 2) +
                   " s around " + fmtNum(dvl_td_, 2) + " s: fit chi2/dof " + fmtNum(td_found_.chi2_per_dof, 3) +
                   " there, " + fmtNum(td_first_.chi2_per_dof_at_center, 3) + " at " + fmtNum(dvl_td_, 2) + " s; " +
                   std::to_string(td_first_.candidates) + " offsets, " + std::to_string(td_first_.dvl_used) +
                   " DVL samples)");
    if (td_found_.at_edge)
      kernel_->summaryWarning(*this, "the DVL time offset's search ended at its edge (" + fmtNum(td, 3) +
                                         " s): the offset may lie outside; widen init.dvl_time_offset_span");
  }

  /// The IMU's white-noise level over the window (first differences, dvl_imu_init_core.hpp), for the
  /// kernel's check of the configured noise densities.
  void addImuScatter(dvio::InitialState& s, double t0, double t1) {
    const std::size_t i0 = imu_.lowerBound(t0);
    std::size_t n = 0;
    while (i0 + n < imu_.size() && imu_.data()[i0 + n].t <= t1) ++n;
    const di::ImuScatter sc = di::imuScatter(imu_.data() + i0, n);
    if (sc.samples == 0) return;
    s.references["imu_gyro_density_measured"] = sc.gyro_density;
    s.references["imu_accel_density_measured"] = sc.accel_density;
    s.references["imu_scatter_window_s"] = sc.span;
  }

  /// Noise of the mean gyro rate over `span` seconds: the rate noise density over sqrt(span); the
  /// tight bias prior of a vehicle that held its attitude (DvlAidedOptions::bg_hold_sigma).
  double meanRateSigma(double span) const { return std::max(gyro_noise_ / std::sqrt(std::max(span, 1e-3)), 1e-7); }

  dvio::InitialState make(double t, const Mat3& R, const Vec3& v_G, const Vec3& bg, const Vec3& up_I,
                          const std::string& method, const Mat3& bg_fit_cov = Mat3::Zero(),
                          bool fit_cov_replaces = false) {
    dvio::InitialState s;
    s.t = t;
    s.q_ItoG = Quat(R).normalized();
    s.p.setZero();
    s.v = v_G;
    s.bg = bg;
    s.ba.setZero();
    s.method = method;
    // Orientation: roll/pitch and yaw sigmas are about G's axes; the error δθ lives in the IMU
    // frame (R = R̂ Exp(δθ) = Exp(R̂ δθ) R̂), hence Σ_θ = R̂ᵀ Σ_G R̂.
    Eigen::Matrix<double, 15, 15> P = Eigen::Matrix<double, 15, 15>::Zero();
    const Eigen::Vector3d sg(sig_rp_ * sig_rp_, sig_rp_ * sig_rp_, sig_yaw_ * sig_yaw_);
    P.block<3, 3>(0, 0) = R.transpose() * sg.asDiagonal() * R;
    P.block<3, 3>(3, 3) = Mat3::Identity() * sig_p_ * sig_p_;
    P.block<3, 3>(6, 6) = Mat3::Identity() * sig_v_ * sig_v_;
    // The DVL-aided fit reports how well it saw the bias (poorly about the vertical when the
    // vehicle turned): that uncertainty adds to the configured one.
    P.block<3, 3>(9, 9) = fit_cov_replaces ? bg_fit_cov : Mat3::Identity() * sig_bg_ * sig_bg_ + bg_fit_cov;
    P.block<3, 3>(12, 12) = Mat3::Identity() * sig_ba_ * sig_ba_;
    if (correlate_) {
      const Mat3 A = di::tiltAccelBiasJacobian(up_I, gravity_);
      const Mat3 Pba = P.block<3, 3>(12, 12);
      P.block<3, 3>(0, 0) += A * Pba * A.transpose();
      P.block<3, 3>(0, 12) = A * Pba;
      P.block<3, 3>(12, 0) = (A * Pba).transpose();
    }
    s.P = 0.5 * (P + P.transpose());
    done_ = true;
    if (kernel_ != nullptr) {
      report(*kernel_, "init_time_s", t);
      report(*kernel_, "dvl_aided", method == "dvl-aided" ? 1.0 : 0.0);
    }
    return s;
  }

  /// Reference pressure at the initial time t from the pressure samples of the window: their mean
  /// for a still vehicle; for a moving one each sample is carried to t through the height change
  /// the DVL-aided solution integrates (P(t) = P_j + ρ g (z_j − z(t)), z up).
  void addPressureReference(dvio::InitialState& s, double t0, double t, bool moving) {
    const std::size_t j0 = pressure_.lowerBound(t0);
    std::size_t n = 0;
    while (j0 + n < pressure_.size() && pressure_.data()[j0 + n].t <= t) ++n;
    if (n == 0) return;
    const di::PressureSampleI* p = pressure_.data() + j0;
    double ref = 0.0;
    if (!moving) {
      ref = di::pressureAt(p, n, t, false);
    } else {
      for (std::size_t j = 0; j < n; ++j) ref += p[j].pa + rho_g_ * solver_.heightRelativeToEnd(p[j].t);
      ref /= static_cast<double>(n);
    }
    s.references["pressure_reference_pa"] = ref;
    // How many samples the reference averages: its error is the sensor noise over √n, which the
    // pressure update carries as an estimated offset (pressure.cpp).
    s.references["pressure_reference_samples"] = static_cast<double>(n);
  }

  std::string motionText(const di::MotionStats& ms) const {
    return "block scatter " + fmtNum(ss_.accel_ratio, 2) + " (accel), " + fmtNum(ss_.gyro_ratio, 2) + " (gyro) of " +
           fmtNum(ss_.threshold, 2) + ", |f| " +
           fmtNum(ss_.force_norm, 3) + " m/s^2 vs g " + fmtNum(gravity_, 3) + " +- " + fmtNum(ss_.force_tolerance, 3) +
           ", vibration " + fmtNum(ss_.accel_vibration, 3) + " m/s^2 " + fmtNum(ss_.gyro_vibration, 4) +
           " rad/s rms, DVL " +
           (ms.dvl_count > 0 ? fmtNum(ms.dvl_speed, 3) + " m/s, " + fmtNum(ms.dvl_accel, 3) + " m/s^2"
                             : std::string("none"));
  }
  /// What a user can set when the vehicle was in fact still (docs/config.md, init).
  std::string whatToSet() const {
    return "If the vehicle was still, check the IMU noise figures (meta.yaml noise:, or the config's imu:), or "
           "allow more slow motion with init.static_accel_allowance (now " +
           fmtNum(standstill_.options().accel_allowance, 3) + " m/s^2) or a higher init.static_percentile; " +
           "with a DVL in the data, add its plugin to the case for the DVL-aided alignment";
  }
  static std::string attitudeText(const dvio::InitialState& s) {
    const Eigen::Vector2d rp = di::rollPitchOf(s.q_ItoG.toRotationMatrix());
    std::string txt = "roll " + fmtNum(rp(0) * kRadToDeg, 3) + " deg, pitch " + fmtNum(rp(1) * kRadToDeg, 3) +
                      " deg, b_g " + fmtVec(s.bg, 5) + " rad/s, v " + fmtVec(s.v, 3) + " m/s";
    const auto it = s.references.find("pressure_reference_pa");
    if (it != s.references.end()) txt += ", pressure reference " + fmtNum(it->second, 1) + " Pa";
    return txt;
  }
  void log(dvio::LogLevel level, const std::string& msg) const {
    if (kernel_ != nullptr) SensorPlugin::log(*kernel_, level, msg);
  }

  dvio::Kernel* kernel_ = nullptr;
  Mode mode_ = Mode::Auto;
  double static_window_ = 2.0, dvl_window_ = 20.0;
  int min_dvl_ = 12;
  double static_dvl_speed_ = 0.1, static_dvl_accel_ = 0.05;
  dvio::StandstillTest standstill_;
  dvio::StandstillStats ss_;
  di::MotionStats last_ms_;
  long dvl_seen_ = 0;
  double gravity_tol_ = 0.02, rho_g_ = 1000.0 * 9.80733, static_velocity_sigma_ = 0.001;
  double gyro_noise_ = 8.0e-5;
  double dvl_max_speed_ = 5.0, gravity_ = 9.80733, dvl_td_ = 0.0, pressure_td_ = 0.0;
  double sig_rp_ = 0.005, sig_yaw_ = 0.001, sig_p_ = 0.001, sig_v_ = 0.05, sig_bg_ = 5e-4, sig_ba_ = 0.02;
  bool correlate_ = true, warned_ = false, done_ = false;
  di::DvlAidedOptions opt_;
  double bg_prior_sigma_ = 0.0, empirical_vertical_sigma_ = 0.0;
  bool bias_figure_given_ = false;
  bool dvl_td_given_ = false, search_td_ = false, searched_ = false;
  double td_span_ = 2.0, td_step_ = 0.05;
  dvio::Chi2Table fit_chi2_{0.999};
  std::string sig_bg_from_;
  di::TimeOffsetSearch td_found_, td_first_;
  std::vector<di::DvlSampleI> td_scratch_;
  double first_reject_t_ = -1.0, best_chi2_ = 0.0, best_k0_t_ = 0.0, best_td_ = 0.0;
  std::optional<di::DvlAidedAlignment> best_;
  std::string doubtful_;
  di::DvlAidedSolver solver_;
  std::vector<di::DvlSampleI> zv_scratch_;
  SlidingBuffer<dvio::ImuSample> imu_;
  SlidingBuffer<di::DvlSampleI> dvl_;
  SlidingBuffer<di::PressureSampleI> pressure_;
  long dvl_new_ = 0;
};

}  // namespace

DVIO_PLUGIN_EXPORT(DvlImuInitPlugin)
