// dvl_velocity: the DVL velocity update of paper §III.C (Eq. 5), with the lever arm through the
// bias-corrected gyro rate and, each switchable, the DVL-IMU rotation and translation, a DVL scale
// factor and the DVL-IMU time offset estimated as calibration variables.  The model and its
// Jacobians live in dvl_velocity_model.hpp (unit-tested against central differences).
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/gap_detector.hpp"
#include "dvio/log.hpp"
#include "dvio/error.hpp"
#include "dvio/kernel.hpp"
#include "dvio/param_geometry.hpp"
#include "dvio/plugin.hpp"
#include "dvio/sensor_plugin.hpp"
#include "dvl_velocity_model.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;

constexpr double kPi = 3.14159265358979323846;

using dvio::fmtNum;

class DvlVelocityPlugin final : public dvio::SensorPlugin {
 public:
  DvlVelocityPlugin()
      : SensorPlugin({"dvl_velocity", "1.0.0",
                      "DVL bottom/ice-track velocity update (paper Eq. 5) with optional extrinsic, scale and "
                      "time-offset calibration",
                      {dvio::Role::SensorUpdate}}) {}

  void declare(dvio::ParamSchema& s) const override {
    s.add("sigma", std::vector<double>{}, "m/s",
          "measurement noise per DVL axis (1 sigma): 3 numbers, or one for every axis; empty: meta.yaml "
          "noise.dvl_velocity_sigma, the recording's own figure");
    s.add("max_speed", 5.0, "m/s", "a velocity component beyond this is a sentinel (lost lock): sample skipped");
    s.add("R_DtoI", std::vector<double>{}, "",
          "DVL-to-IMU rotation ^I_D R as quaternion x,y,z,w; empty: meta.yaml imu_T_dvl");
    s.add("p_ID", std::vector<double>{}, "m", "DVL origin in the IMU frame ^I p_D; empty: meta.yaml imu_T_dvl");
    s.add("scale", 1.0, "", "initial DVL scale factor s (z = s h)");
    s.add("time_offset", 0.0, "s",
          "initial DVL time offset t_d (t_IMU = t_DVL + t_d); when not given, the initializer's (meta.yaml "
          "time_offsets.dvl, or the offset its search found), else 0");
    s.add("estimate_rotation", false, "estimate ^I_D R as a calibration variable");
    s.add("sigma_rotation", 0.02, "rad", "prior sigma of the DVL-IMU rotation (each axis)");
    s.add("estimate_translation", false, "estimate ^I p_D as a calibration variable");
    s.add("sigma_translation", 0.02, "m", "prior sigma of the DVL-IMU translation (each axis)");
    s.add("estimate_scale", false, "estimate the DVL scale factor");
    s.add("sigma_scale", 0.05, "", "prior sigma of the scale factor");
    s.add("estimate_time_offset", false, "estimate the DVL-IMU time offset t_d");
    s.add("estimate_searched_time_offset", true,
          "when the recording gives no DVL time offset and the initializer searched it, estimate t_d from the "
          "search's result and sigma (a clock found from 20 s of data is refined by the whole run)");
    s.add("sigma_time_offset", 0.1, "s", "prior sigma of the time offset");
    s.add("angular_accel_window", 0.1, "s",
          "span of the gyro difference giving the angular acceleration in the time-offset Jacobian; 0 neglects it");
    s.add("chi2_multiplier", -1.0, "", "chi-square gate multiplier; negative: filter.chi2_multiplier");
    s.add("silence_periods", 5.0, "",
          "no usable sample for this many of the DVL's own periods (meta.yaml rates.dvl, else the median "
          "interval of its first samples): the DVL is reported silent");
    s.add("timing_sigma", -1.0, "s",
          "uncertainty of the sample's time, as noise dh/dt * sigma: a DVL reports the velocity averaged over its "
          "ping interval, so a vehicle that accelerates or turns within it sees the average, not the instant; "
          "negative: the DVL's period / sqrt(12) (a uniform average over one period), with the initializer's "
          "time-offset sigma added when t_d is not estimated");
    s.add("frame", "dvl",
          "sensor frame this DVL's calibration is registered under (other plugins, e.g. pressure and "
          "dvl_enhancer, find the estimated extrinsic by it); two DVLs that both estimate need their own");
    s.add("late_tolerance", 0.3, "s",
          "with t_d estimated: a sample whose validity time fell this much behind the filter is still used");
    // Physically sensible ranges (issue 17); values outside are file:line errors.
    s.range("sigma", 1e-5, 10.0);
    s.range("max_speed", 0.01, 100.0);
    s.range("R_DtoI", -1.0, 1.0);
    s.range("p_ID", -100.0, 100.0);
    s.range("scale", 0.5, 2.0);
    s.range("time_offset", -60.0, 60.0);
    s.range("sigma_rotation", 1e-6, 3.2);
    s.range("sigma_translation", 1e-6, 10.0);
    s.range("sigma_scale", 1e-6, 1.0);
    s.range("sigma_time_offset", 1e-6, 10.0);
    s.range("angular_accel_window", 0.0, 10.0);
    s.range("chi2_multiplier", -1.0, 1000.0);
    s.range("silence_periods", 1.5, 1e5);
    s.range("late_tolerance", 0.0, 60.0);
    s.range("timing_sigma", -1.0, 10.0);
  }

  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    // Every rejected value names the file, line and key (Params::invalid and its checks).
    std::vector<double> sig = p.positiveList("sigma");
    const auto& meta = k.meta();
    std::string sigma_from = "config " + p.where("sigma");
    if (sig.empty()) {
      // A noise-free dataset declares 0: the update needs a positive figure (1 mm/s floor).
      sig.assign(3, std::max(meta.dvl_velocity_sigma, 1e-3));
      const auto g = meta.given.find("noise.dvl_velocity_sigma");
      sigma_from = g != meta.given.end() ? "dataset " + g->second
                   : meta.given.empty()  ? std::string("dataset (its own figure)")
                                         : std::string("built-in default: the dataset does not give noise.dvl_velocity_sigma");
    } else if (sig.size() == 1) {
      sig.assign(3, sig[0]);  // one figure for every axis (a sweep's scalar)
    } else if (sig.size() != 3) {
      throw p.invalid("sigma", "needs 3 numbers (m/s, one per DVL axis), one for all, or none (meta.yaml), but has " +
                                   std::to_string(sig.size()));
    }
    R_noise_ = Eigen::Vector3d(sig[0] * sig[0], sig[1] * sig[1], sig[2] * sig[2]).asDiagonal();
    max_speed_ = p.positive("max_speed");
    alpha_window_ = p.nonNegative("angular_accel_window");
    chi2_multiplier_ = p.get<double>("chi2_multiplier");
    silence_periods_ = p.positive("silence_periods");
    timing_sigma_ = p.get<double>("timing_sigma");
    if (k.meta().given.count("rates.dvl") && k.meta().dvl_rate > 0.0) setPeriod(1.0 / k.meta().dvl_rate);
    late_tolerance_ = p.nonNegative("late_tolerance");
    kernel_ = &k;
    frame_ = p.get<std::string>("frame");
    if (frame_.empty()) throw p.invalid("frame", "is empty; it names the DVL's sensor frame, e.g. dvl");

    // Extrinsics: meta.yaml unless the config overrides them.
    const Quat q = dvio::quaternionParam(p, "R_DtoI", meta.imu_T_dvl.q);
    const Vec3 t = dvio::vec3Param(p, "p_ID", meta.imu_T_dvl.p, "m");
    const double scale = p.positive("scale");
    td_given_ = p.given("time_offset");
    const double td = td_given_ ? p.finite("time_offset") : meta.time_offset_dvl;
    sigma_td_ = p.positive("sigma_time_offset");
    if (!std::isfinite(td))
      throw p.invalid("time_offset", "is not given and meta.yaml's time_offsets.dvl is not a finite number of seconds");

    // Made here and, when estimated, handed to the kernel, which owns them from then on; this plugin
    // keeps read-only handles (its Jacobians' keys).  One not estimated holds the fixed value.
    const std::string n = instanceName();
    const auto R_DtoI = std::make_shared<dvio::RotationVar>(n + ".R_DtoI", q);
    const auto p_ID = std::make_shared<dvio::Vec3Var>(n + ".p_ID", t);
    const auto scale_var = std::make_shared<dvio::ScalarVar>(n + ".scale", dvio::ScalarVar::Vec::Constant(scale));
    const auto td_var = std::make_shared<dvio::ScalarVar>(n + ".t_d", dvio::ScalarVar::Vec::Constant(td));
    R_DtoI_ = R_DtoI;
    p_ID_ = p_ID;
    scale_ = scale_var;
    td_ = td_var;

    est_rot_ = p.get<bool>("estimate_rotation");
    est_trans_ = p.get<bool>("estimate_translation");
    est_scale_ = p.get<bool>("estimate_scale");
    est_td_ = p.get<bool>("estimate_time_offset");
    est_searched_td_ = p.get<bool>("estimate_searched_time_offset");
    // Registered under what they are (the DVL frame's extrinsic, ...), not only by name.
    using K = dvio::CalibrationKind;
    if (est_rot_) registerAs(k, K::ExtrinsicRotation, R_DtoI, p.positive("sigma_rotation"));
    if (est_trans_) registerAs(k, K::ExtrinsicTranslation, p_ID, p.positive("sigma_translation"));
    if (est_scale_) registerAs(k, K::Scale, scale_var, p.positive("sigma_scale"));
    if (est_td_) registerAs(k, K::TimeOffset, td_var, p.positive("sigma_time_offset"));

    k.subscribe(*this, dvio::mtype::kDvl);
    mutable_kernel_ = &k;
    k.setupNote(*this, "sigma = [" + fmtNum(sig[0]) + ", " + fmtNum(sig[1]) + ", " + fmtNum(sig[2]) + "] m/s (" +
                           sigma_from + ")");
    log(k, dvio::LogLevel::Info,
        std::string("configured: sigma [") + fmtNum(sig[0]) + ", " + fmtNum(sig[1]) + ", " + fmtNum(sig[2]) +
            "] m/s, t_d " + fmtNum(td) + " s, scale " + fmtNum(scale, 4) + "; estimating" +
            (est_rot_ ? " rotation" : "") + (est_trans_ ? " translation" : "") + (est_scale_ ? " scale" : "") +
            (est_td_ ? " time-offset" : "") + (!(est_rot_ || est_trans_ || est_scale_ || est_td_) ? " nothing" : ""));

    lin_.reset(3);
  }

  /// t_IMU = t_DVL + t_d with the current estimate of t_d (docs/conventions.md, Time).
  /// While t_d is being estimated each correction moves the next processing times; a decrease
  /// would put a sample behind the filter's time and the kernel would drop it.  A sample that falls
  /// less than late_tolerance behind is processed at the filter's time instead, and its prediction
  /// is carried back to the validity time with dh/dt (onMeasurement).
  double processingTime(const dvio::Measurement& m) const override {
    adoptInitialTimeOffset();
    const double t = m.t + td_->value()(0);
    if (est_td_ && kernel_ != nullptr) {
      const double now = kernel_->state().time;
      if (t < now && t > now - late_tolerance_) return now;
    }
    return t;
  }

  void onMeasurement(const dvio::Measurement& m, dvio::Kernel& k) override {
    const dvio::DvlVelocity& d = as<dvio::DvlVelocity>(m);
    adoptInitialTimeOffset();
    ++counts_.received;
    // Without meta.yaml rates.dvl the silence threshold comes from the first intervals.
    if (!(usable_.threshold() < 1e300)) {
      if (first_t_.size() < 8) first_t_.push_back(m.t);
      if (first_t_.size() == 8) {
        std::vector<double> dt;
        for (std::size_t i = 1; i < first_t_.size(); ++i) dt.push_back(first_t_[i] - first_t_[i - 1]);
        std::nth_element(dt.begin(), dt.begin() + 3, dt.end());
        setPeriod(std::max(dt[3], 1e-3));
      }
    }
    if (!dvio::dvl::dvlSampleUsable(d.v, d.valid, max_speed_)) {
      ++invalid_;
      // Flagged or sentinel samples keep arriving during a loss of lock: say when it started.
      if (usable_.silentSince(m.t))
        log(k, dvio::LogLevel::Warn,
            "DVL went silent at t = " + fmtNum(usable_.last()) + " s (no usable sample since; invalid or sentinel)");
      return;
    }
    // The SDK's gap detector on the usable samples.  A gap with no samples at all is logged by the
    // kernel's stream watch (the same detector on every stream); a gap of invalid samples only
    // this plugin can see.
    const bool was_silent = usable_.silent();
    if (const auto gap = usable_.sample(m.t); gap && was_silent)
      log(k, dvio::LogLevel::Warn,
          "DVL back at t = " + fmtNum(m.t) + " s after " + fmtNum(gap->length, 2) +
              " s without a usable sample (from t = " + fmtNum(gap->from) + " s)");

    const dvio::State& s = k.state();
    const double t = s.time;  // processingTime(m): the kernel propagated the state there
    // Validity time minus the state's time: 0 unless the sample came slightly late (see
    // processingTime); then h is extrapolated by dh/dt = ∂h/∂t_d over the difference.
    const double lag = m.t + td_->value()(0) - t;
    const dvio::ImuReading imu = k.imuAt(t);
    dvio::dvl::DvlModelInput in;
    in.R_ItoG = s.imu.q->R();
    in.v_G = s.imu.v->value();
    in.w_m = imu.w;
    in.bg = s.imu.bg->value();
    in.R_DtoI = R_DtoI_->R();
    in.p_ID = p_ID_->value();
    in.scale = scale_->value()(0);
    in.a_m = imu.a;
    in.ba = s.imu.ba->value();
    in.gravity = k.gravity();
    if (est_td_ && alpha_window_ > 0.0) {
      // Angular acceleration for the lever-arm part of dh/dt: central gyro difference (the bias is
      // constant over the span, so raw readings suffice).
      const double h = 0.5 * alpha_window_;
      in.alpha = (k.imuAt(t + h).w - k.imuAt(t - h).w) / alpha_window_;
    }
    const dvio::dvl::DvlModelOutput out = dvio::dvl::evaluateDvl(in);
    // Jacobians at the first estimate of the IMU attitude and velocity (FEJ, variable.hpp), the
    // prediction h (the residual) at the current estimate.
    dvio::dvl::DvlModelInput in_fej = in;
    in_fej.R_ItoG = s.imu.q->fejR();
    in_fej.v_G = s.imu.v->fej();
    const dvio::dvl::DvlModelOutput jac = dvio::dvl::evaluateDvl(in_fej);

    // Each Jacobian block bound to its variable: the IMU blocks always, then the estimated
    // calibration variables (rebuilt each time without allocation, so that it always names the
    // kernel's current state variables).
    lin_.reset(3);
    lin_.add(s.imu.q, jac.H_theta);
    lin_.add(s.imu.v, jac.H_v);
    lin_.add(s.imu.bg, jac.H_bg);
    if (est_rot_) lin_.add(R_DtoI_, jac.H_R_DtoI);
    if (est_trans_) lin_.add(p_ID_, jac.H_p_ID);
    if (est_scale_) lin_.add(scale_, jac.H_scale);
    if (est_td_) lin_.add(td_, jac.H_td);
    lin_.residual() = d.v - out.h;
    if (lag != 0.0) lin_.residual() -= out.H_td * lag;
    lin_.noise() = R_noise_;
    // Timing noise: the velocity is the ping interval's average and its stamp is known to
    // sigma_t; to first order the residual then carries dh/dt · δt (dh/dt = ∂h/∂t_d).
    const double st2 = timingVariance();
    if (st2 > 0.0) lin_.noise() += out.H_td * out.H_td.transpose() * st2;
    const Vec3 r = lin_.r();

    dvio::UpdateOptions opt;
    opt.who = instanceName();
    opt.chi2_multiplier = chi2_multiplier_;
    const dvio::UpdateResult res = k.update(lin_, opt);
    if (!counts_.count(res) && k.logger().enabled(dvio::LogLevel::Debug))
      log(k, dvio::LogLevel::Debug,
          "update at t = " + fmtNum(t) + " s rejected: chi2 " + fmtNum(res.chi2, 1) + " > " + fmtNum(res.threshold, 1) +
              ", residual [" + fmtNum(r(0)) + ", " + fmtNum(r(1)) + ", " + fmtNum(r(2)) + "] m/s");
  }

 private:
  /// After the counters (received, accepted, rejected, invalid): the DVL's silences and the
  /// estimated calibration.
  void summarize(dvio::Kernel& k) override {
    report(k, "silent_gaps", static_cast<double>(usable_.gaps()));
    report(k, "longest_gap_s", usable_.longest());
    const Eigen::MatrixXd& P = k.state().covariance();
    auto sigma = [&](const dvio::VariableConstPtr& v) { return v->inState() ? std::sqrt(P(v->index(), v->index())) : 0.0; };
    if (est_scale_) {
      report(k, "scale", scale_->value()(0));
      report(k, "scale_sigma", sigma(scale_));
    }
    if (est_td_) {
      report(k, "time_offset_s", td_->value()(0));
      report(k, "time_offset_sigma_s", sigma(td_));
    }
    if (est_trans_) {
      const Vec3 t = p_ID_->value();
      report(k, "p_ID_x", t.x());
      report(k, "p_ID_y", t.y());
      report(k, "p_ID_z", t.z());
    }
    if (est_rot_) {
      const Vec3 d = dvio::logSO3(k.meta().imu_T_dvl.R().transpose() * R_DtoI_->R());
      report(k, "rotation_change_deg", d.norm() * 180.0 / kPi);
    }
    if (usable_.silent())
      log(k, dvio::LogLevel::Warn, "DVL still silent at the end of the run (since t = " + fmtNum(usable_.last()) + " s)");
  }

  void setPeriod(double period) {
    period_ = period;
    usable_.setThreshold(silence_periods_ * period);
  }
  /// sigma_t² of timing_sigma (see its declaration).
  double timingVariance() const {
    if (timing_sigma_ >= 0.0) return timing_sigma_ * timing_sigma_;
    const double avg = period_ > 0.0 ? period_ / std::sqrt(12.0) : 0.0;
    return avg * avg + (est_td_ ? 0.0 : td_sigma_init_ * td_sigma_init_);
  }

  /// The life cycle has no step between the initialization and the first measurement (bind() comes
  /// before the initialization), so the first call after it (processingTime, before any DVL sample
  /// is merged) takes the offset the initializer used (InitialState::references
  /// "time_offset.<frame>": meta.yaml's, or its search's) unless this plugin's own time_offset is
  /// given: one DVL clock for the alignment and the update.  With estimate_time_offset the search's
  /// sigma becomes t_d's prior; the kernel sets the value of an estimated t_d (resetPrior), a fixed
  /// one is a new plugin-held value.  A searched offset is registered here, after bind(): the
  /// kernel's calibration slot passes it to the plugins that bound the DVL frame's time offset.
  void adoptInitialTimeOffset() const {
    if (adopted_ || mutable_kernel_ == nullptr) return;
    const dvio::InitialState* init = mutable_kernel_->initialState();
    if (init == nullptr) return;
    adopted_ = true;
    if (td_given_) return;
    const auto it = init->references.find("time_offset." + frame_);
    if (it == init->references.end()) return;
    const dvio::ScalarVar::Vec td = dvio::ScalarVar::Vec::Constant(it->second);
    const auto sg = init->references.find("time_offset_sigma." + frame_);
    std::string prior;
    if (sg != init->references.end()) td_sigma_init_ = sg->second;
    if (!td_->inState()) td_ = std::make_shared<const dvio::ScalarVar>(td_->name(), td);
    // A searched offset (the recording did not give one) becomes a calibration variable from here.
    if (!est_td_ && est_searched_td_ && sg != init->references.end()) {
      est_td_ = true;
      const auto v = std::make_shared<dvio::ScalarVar>(td_->name(), td);
      mutable_kernel_->registerCalibration(*this, {dvio::CalibrationKind::TimeOffset, frame_}, v,
                                           Eigen::MatrixXd::Identity(1, 1) * sigma_td_ * sigma_td_);
      td_ = v;
    }
    if (est_td_ && td_->inState()) {
      const double sigma = sg != init->references.end() ? std::max(sg->second, 1e-4) : sigma_td_;
      mutable_kernel_->resetPrior(td_, td, Eigen::MatrixXd::Constant(1, 1, sigma * sigma));
      prior = ", prior sigma " + fmtNum(sigma, 3) + " s";
    }
    mutable_kernel_->setupNote(*this, "t_d = " + fmtNum(it->second, 3) + " s (the initializer's" +
                                          std::string(sg != init->references.end() ? ", searched" : "") + ")" + prior);
  }

  void registerAs(dvio::Kernel& k, dvio::CalibrationKind kind, const dvio::VariablePtr& v, double sigma) const {
    k.registerCalibration(*this, {kind, frame_}, v, Eigen::MatrixXd::Identity(v->size(), v->size()) * sigma * sigma);
  }
  std::shared_ptr<const dvio::RotationVar> R_DtoI_;
  std::shared_ptr<const dvio::Vec3Var> p_ID_;
  std::shared_ptr<const dvio::ScalarVar> scale_;
  mutable std::shared_ptr<const dvio::ScalarVar> td_;  ///< replaced at the initialization (adoptInitialTimeOffset)
  bool est_rot_ = false, est_trans_ = false, est_scale_ = false, est_searched_td_ = true;
  mutable bool est_td_ = false;  ///< may turn on at the initialization (estimate_searched_time_offset)
  Eigen::MatrixXd R_noise_ = Eigen::MatrixXd::Identity(3, 3);
  double max_speed_ = 5.0, alpha_window_ = 0.1, chi2_multiplier_ = -1.0;
  double late_tolerance_ = 0.3;
  const dvio::Kernel* kernel_ = nullptr;

  std::string frame_ = "dvl";
  dvio::Linearization lin_;

  UpdateCounts counts_{*this};         ///< received, accepted, rejected (reported first)
  Counter invalid_{*this, "invalid"};  ///< flagged invalid or sentinel samples
  dvio::GapDetector usable_;  ///< usable samples (bottom lock), silence_periods of the DVL's period
  double silence_periods_ = 5.0, sigma_td_ = 0.1, timing_sigma_ = -1.0, period_ = 0.0;
  mutable double td_sigma_init_ = 0.0;
  std::vector<double> first_t_;
  bool td_given_ = false;
  mutable bool adopted_ = false;
  dvio::Kernel* mutable_kernel_ = nullptr;
};

}  // namespace

DVIO_PLUGIN_EXPORT(DvlVelocityPlugin)
