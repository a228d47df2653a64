// pressure: the depth update of paper §III.D (Eq. 6).  Absolute pressure is turned into a height
// change of the sensor since the reference, z = −(d − d_ref) with d = P / (ρ g), and predicted
// from the state through the sensor's lever arm (pressure_model.hpp, unit-tested against central
// differences).  When a plugin estimates the DVL-IMU extrinsics, they enter this update too: the
// kernel is asked for the extrinsic of the DVL's sensor frame (CalibrationKey), whichever instance
// registered it, and the run log says once which values the update uses.
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/log.hpp"
#include "dvio/error.hpp"
#include "dvio/kernel.hpp"
#include "dvio/param_geometry.hpp"
#include "dvio/plugin.hpp"
#include "dvio/sensor_plugin.hpp"
#include "pressure_model.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;

using dvio::fmtNum;

class PressurePlugin final : public dvio::SensorPlugin {
 public:
  PressurePlugin()
      : SensorPlugin({"pressure", "1.0.0", "pressure-sensor depth update (paper Eq. 6) with the sensor lever arm",
                      {dvio::Role::SensorUpdate}}) {}

  void declare(dvio::ParamSchema& s) const override {
    s.add("sigma", 0.0, "m", "depth noise (1 sigma); 0: meta.yaml pressure_sigma (Pa) / (rho g)");
    s.add("density", 0.0, "kg/m^3", "water density rho; 0: meta.yaml water_density");
    s.add("gravity", 0.0, "m/s^2", "gravity for P = rho g d; 0: meta.yaml gravity");
    s.add("time_offset", 0.0, "s",
          "pressure time offset t_d (t_IMU = t_P + t_d); when not given, meta.yaml time_offsets.pressure");
    s.add("reference_samples", 4, "",
          "samples averaged for the reference pressure when the initializer gives none");
    s.add("dvl_frame", "dvl",
          "sensor frame of the DVL whose extrinsic this update uses: the estimated one when a plugin "
          "estimates it (dvl_velocity's frame), else R_DtoI/p_ID or meta.yaml's imu_T_dvl");
    s.add("R_DtoI", std::vector<double>{}, "",
          "DVL-to-IMU rotation as quaternion x,y,z,w when not estimated; empty: meta.yaml imu_T_dvl");
    s.add("p_ID", std::vector<double>{}, "m", "DVL origin in the IMU frame when not estimated; empty: meta.yaml");
    s.add("p_DP", std::vector<double>{}, "m", "pressure port in the DVL frame; empty: meta.yaml dvl_T_pressure");
    s.add("chi2_multiplier", -1.0, "", "chi-square gate multiplier; negative: filter.chi2_multiplier");
    // Physically sensible ranges (issue 17); values outside are file:line errors.
    s.range("sigma", 0.0, 100.0);
    s.range("density", 0.0, 1100.0);
    s.range("gravity", 0.0, 9.9);
    s.range("time_offset", -60.0, 60.0);
    s.range("reference_samples", 1.0, 1e5);
    s.range("R_DtoI", -1.0, 1.0);
    s.range("p_ID", -100.0, 100.0);
    s.range("p_DP", -100.0, 100.0);
    s.range("chi2_multiplier", -1.0, 1000.0);
  }

  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    // Every rejected value names the file, line and key (Params::invalid and its checks).
    const auto& meta = k.meta();
    density_ = p.get<double>("density");
    if (density_ == 0.0) density_ = meta.water_density;
    if (!(density_ > 0.0) || !std::isfinite(density_))
      throw p.invalid("density", "must be a positive number of kg/m^3, or 0 to take meta.yaml's water_density (got " +
                                     fmtNum(density_, 1) + ")");
    gravity_ = p.get<double>("gravity");
    if (gravity_ == 0.0) gravity_ = meta.gravity;
    if (!(gravity_ > 0.0) || !std::isfinite(gravity_))
      throw p.invalid("gravity", "must be a positive number of m/s^2, or 0 to take meta.yaml's gravity (got " +
                                     fmtNum(gravity_, 5) + ")");
    sigma_ = p.get<double>("sigma");
    std::string sigma_from = "config " + p.where("sigma");
    // 0: meta.yaml's figure, floored at 1 mm (a noise-free dataset declares 0).
    if (sigma_ == 0.0) {
      sigma_ = std::max(meta.pressure_sigma / (density_ * gravity_), 1e-3);
      const auto g = meta.given.find("noise.pressure_sigma");
      sigma_from = fmtNum(meta.pressure_sigma, 4) + " Pa / (rho g), " +
                   (g != meta.given.end() ? "dataset " + g->second
                    : meta.given.empty()  ? std::string("dataset (its own figure)")
                                          : std::string("built-in default: the dataset does not give noise.pressure_sigma"));
    }
    if (!(sigma_ > 0.0) || !std::isfinite(sigma_))
      throw p.invalid("sigma", "must be a positive number of m, or 0 to take meta.yaml's pressure_sigma (got " +
                                   fmtNum(sigma_) + ")");
    time_offset_ = p.given("time_offset") ? p.finite("time_offset") : meta.time_offset_pressure;
    reference_samples_ = p.atLeast("reference_samples", 1);
    dvl_frame_ = p.get<std::string>("dvl_frame");
    ref_offset_ = std::make_shared<const dvio::ScalarVar>(instanceName() + ".z_ref");
    chi2_multiplier_ = p.get<double>("chi2_multiplier");

    // Extrinsics: meta.yaml unless the config overrides them.
    q_DtoI_ = dvio::quaternionParam(p, "R_DtoI", meta.imu_T_dvl.q);
    p_ID_ = dvio::vec3Param(p, "p_ID", meta.imu_T_dvl.p, "m");
    p_DP_ = dvio::vec3Param(p, "p_DP", meta.dvl_T_pressure.p, "m");

    k.subscribe(*this, dvio::mtype::kPressure);
    k.setupNote(*this, "sigma = " + fmtNum(sigma_, 4) + " m (" + sigma_from + ")");
    lin_.reset(1);
    log(k, dvio::LogLevel::Info,
        "configured: sigma " + fmtNum(sigma_) + " m, rho " + fmtNum(density_, 1) + " kg/m^3, g " +
            fmtNum(gravity_, 5) + " m/s^2, t_d " + fmtNum(time_offset_) + " s");
  }

  /// The DVL extrinsic: the estimated one when a plugin registers it for the DVL frame (bound once,
  /// whatever the plugins' order in the config), else the fixed values.  Registered with another
  /// type than a rotation and a 3-vector, it is an error at start (Kernel::bindCalibration).
  void bind(dvio::Kernel& k) override {
    using K = dvio::CalibrationKind;
    R_cal_ = k.bindCalibration<dvio::RotationVar>(*this, {K::ExtrinsicRotation, dvl_frame_});
    p_cal_ = k.bindCalibration<dvio::Vec3Var>(*this, {K::ExtrinsicTranslation, dvl_frame_});
    auto from = [](const std::string& owner) {
      return !owner.empty() ? "estimated by '" + owner + "'"
                            : std::string("fixed (config or meta.yaml imu_T_dvl: no plugin estimates it)");
    };
    log(k, dvio::LogLevel::Info,
        "DVL frame '" + dvl_frame_ + "': rotation " + from(R_cal_.owner()) + ", translation " + from(p_cal_.owner()));
  }

  double processingTime(const dvio::Measurement& m) const override { return m.t + time_offset_; }

  void onMeasurement(const dvio::Measurement& m, dvio::Kernel& k) override {
    const dvio::PressureReading& pr = as<dvio::PressureReading>(m);
    ++counts_.received;
    if (!std::isfinite(pr.pascal) || !(pr.pascal > 0.0)) {
      ++invalid_;
      return;
    }
    const dvio::State& s = k.state();
    const std::shared_ptr<const dvio::RotationVar> R_var = R_cal_.variable();
    const std::shared_ptr<const dvio::Vec3Var> p_var = p_cal_.variable();
    dvio::pressure::PressureModelInput in;
    in.R_ItoG = s.imu.q->R();
    in.p_I = s.imu.p->value();
    in.R_DtoI = R_var ? R_var->R() : q_DtoI_.toRotationMatrix();
    in.p_ID = p_var ? p_var->value() : p_ID_;
    in.p_DP = p_DP_;

    if (!have_reference_ && !takeReference(pr.pascal, in, k)) return;
    in.z_ref = z_ref_;
    // The reference pressure is an average of noisy samples: its error, an offset of every height
    // that follows, is estimated (prior: the noise over √n), not taken as exact.
    const double b = ref_offset_->value()(0);

    const dvio::pressure::PressureModelOutput pred = dvio::pressure::evaluatePressure(in);
    // Jacobians at the first estimate of the IMU pose (FEJ, variable.hpp), the prediction (the
    // residual) at the current estimate.
    dvio::pressure::PressureModelInput in_fej = in;
    in_fej.R_ItoG = s.imu.q->fejR();
    in_fej.p_I = s.imu.p->fej();
    const dvio::pressure::PressureModelOutput out = dvio::pressure::evaluatePressure(in_fej);
    const double z = dvio::pressure::heightFromPressure(pr.pascal, p_ref_, density_, gravity_);
    lin_.reset(1);
    lin_.add(s.imu.q, out.H_theta);
    lin_.add(s.imu.p, out.H_p);
    if (R_var && R_var->inState()) lin_.add(R_var, out.H_R_DtoI);
    if (p_var && p_var->inState()) lin_.add(p_var, out.H_p_ID);
    if (ref_offset_->inState()) lin_.add(ref_offset_, Eigen::Matrix<double, 1, 1>::Ones());
    lin_.residual()(0) = z - (pred.h + b);
    lin_.noise()(0, 0) = sigma_ * sigma_;

    dvio::UpdateOptions opt;
    opt.who = instanceName();
    opt.chi2_multiplier = chi2_multiplier_;
    counts_.count(k.update(lin_, opt));
  }

 private:
  /// After the counters (received, accepted, rejected, invalid): the reference pressure.
  void summarize(dvio::Kernel& k) override {
    if (have_reference_) report(k, "reference_pa", p_ref_);
  }

  /// Reference pressure and the sensor height it belongs to.  From the initializer when it gave
  /// one (taken at InitialState::t, so the height is that of the initial state), else the mean of
  /// the first samples paired with the mean predicted sensor height at those samples.
  bool takeReference(double pa, const dvio::pressure::PressureModelInput& in, dvio::Kernel& k) {
    const dvio::InitialState* init = k.initialState();
    if (init != nullptr) {
      const auto it = init->references.find("pressure_reference_pa");
      if (it != init->references.end() && std::isfinite(it->second)) {
        p_ref_ = it->second;
        z_ref_ = dvio::pressure::sensorHeight(init->q_ItoG.toRotationMatrix(), init->p, in.R_DtoI, in.p_ID, in.p_DP);
        have_reference_ = true;
        const auto n = init->references.find("pressure_reference_samples");
        registerReferenceOffset(k, n != init->references.end() ? n->second : 1.0);
        log(k, dvio::LogLevel::Info,
            "reference pressure " + fmtNum(p_ref_, 1) + " Pa from the initializer (t = " + fmtNum(init->t) + " s)");
        return true;
      }
    }
    ref_sum_pa_ += pa;
    ref_sum_z_ += dvio::pressure::sensorHeight(in.R_ItoG, in.p_I, in.R_DtoI, in.p_ID, in.p_DP);
    if (++ref_count_ < reference_samples_) return false;
    p_ref_ = ref_sum_pa_ / ref_count_;
    z_ref_ = ref_sum_z_ / ref_count_;
    have_reference_ = true;
    registerReferenceOffset(k, static_cast<double>(ref_count_));
    log(k, dvio::LogLevel::Info,
        "reference pressure " + fmtNum(p_ref_, 1) + " Pa from the first " + std::to_string(ref_count_) +
            " samples (no initializer reference)");
    return false;  // the samples that made the reference carry no information beyond it
  }

  /// The reference's height offset b (z = z_P − z_ref + b) as a state variable with the prior of
  /// an average of n samples of the height noise.
  void registerReferenceOffset(dvio::Kernel& k, double n) {
    if (ref_offset_->inState()) return;
    const double s = sigma_ / std::sqrt(std::max(1.0, n));
    const auto b = std::make_shared<dvio::ScalarVar>(ref_offset_->name());  // b = 0: the kernel owns it from here
    k.registerVariable(b, Eigen::MatrixXd::Constant(1, 1, s * s));
    ref_offset_ = b;
  }

  double sigma_ = 0.02, density_ = 1000.0, gravity_ = 9.80733, time_offset_ = 0.0, chi2_multiplier_ = -1.0;
  int reference_samples_ = 4;
  std::string dvl_frame_;
  dvio::CalibrationRef<dvio::RotationVar> R_cal_;
  dvio::CalibrationRef<dvio::Vec3Var> p_cal_;
  Quat q_DtoI_ = Quat::Identity();
  Vec3 p_ID_ = Vec3::Zero(), p_DP_ = Vec3::Zero();

  bool have_reference_ = false;
  double p_ref_ = 0.0, z_ref_ = 0.0, ref_sum_pa_ = 0.0, ref_sum_z_ = 0.0;
  int ref_count_ = 0;

  dvio::Linearization lin_;
  std::shared_ptr<const dvio::ScalarVar> ref_offset_ = std::make_shared<const dvio::ScalarVar>("pressure.z_ref");
  UpdateCounts counts_{*this};         ///< received, accepted, rejected (reported first)
  Counter invalid_{*this, "invalid"};  ///< non-finite or non-positive pressures
};

}  // namespace

DVIO_PLUGIN_EXPORT(PressurePlugin)
