// pressure: the depth update of paper §III.D (Eq. 6).  Absolute pressure is turned into a height
// change of the sensor since the reference, z = −(d − d_ref) with d = P / (ρ g), and predicted
// from the state through the sensor's lever arm (pressure_model.hpp, unit-tested against central
// differences).  When the DVL plugin estimates the DVL-IMU extrinsics, they enter this update too
// (looked up by name in the state's calibration variables: "<dvl instance>.R_DtoI", ".p_ID").
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/log.hpp"
#include "dvio/error.hpp"
#include "dvio/kernel.hpp"
#include "dvio/param_geometry.hpp"
#include "dvio/plugin.hpp"
#include "pressure_model.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;

using dvio::fmtNum;

class PressurePlugin final : public dvio::Plugin {
 public:
  dvio::PluginInfo info() const override {
    return {"pressure", "1.0.0", "pressure-sensor depth update (paper Eq. 6) with the sensor lever arm",
            {dvio::Role::SensorUpdate}};
  }

  void declare(dvio::ParamSchema& s) const override {
    s.add("sigma", 0.0, "m", "depth noise (1 sigma); 0: meta.yaml pressure_sigma (Pa) / (rho g)");
    s.add("density", 0.0, "kg/m^3", "water density rho; 0: meta.yaml water_density");
    s.add("gravity", 0.0, "m/s^2", "gravity for P = rho g d; 0: meta.yaml gravity");
    s.add("time_offset", 0.0, "s",
          "pressure time offset t_d (t_IMU = t_P + t_d); when not given, meta.yaml time_offset_pressure");
    s.add("reference_samples", 4, "",
          "samples averaged for the reference pressure when the initializer gives none");
    s.add("dvl_instance", "dvl_velocity",
          "DVL plugin instance whose estimated extrinsics (<instance>.R_DtoI, <instance>.p_ID) this update uses");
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
    // 0: meta.yaml's figure, floored at 1 mm (a noise-free dataset declares 0).
    if (sigma_ == 0.0) sigma_ = std::max(meta.pressure_sigma / (density_ * gravity_), 1e-3);
    if (!(sigma_ > 0.0) || !std::isfinite(sigma_))
      throw p.invalid("sigma", "must be a positive number of m, or 0 to take meta.yaml's pressure_sigma (got " +
                                   fmtNum(sigma_) + ")");
    time_offset_ = p.given("time_offset") ? p.finite("time_offset") : meta.time_offset_pressure;
    reference_samples_ = p.atLeast("reference_samples", 1);
    dvl_instance_ = p.get<std::string>("dvl_instance");
    chi2_multiplier_ = p.get<double>("chi2_multiplier");

    // Extrinsics: meta.yaml unless the config overrides them.
    q_DtoI_ = dvio::quaternionParam(p, "R_DtoI", meta.imu_T_dvl.q);
    p_ID_ = dvio::vec3Param(p, "p_ID", meta.imu_T_dvl.p, "m");
    p_DP_ = dvio::vec3Param(p, "p_DP", meta.dvl_T_pressure.p, "m");

    k.subscribe(*this, dvio::mtype::kPressure);
    H_.setZero(1, 6);
    r_.setZero(1);
    R_noise_ = Eigen::MatrixXd::Constant(1, 1, sigma_ * sigma_);
    vars_.reserve(4);
    log(k, dvio::LogLevel::Info,
        "configured: sigma " + fmtNum(sigma_) + " m, rho " + fmtNum(density_, 1) + " kg/m^3, g " +
            fmtNum(gravity_, 5) + " m/s^2, t_d " + fmtNum(time_offset_) + " s");
  }

  double processingTime(const dvio::Measurement& m) const override { return m.t + time_offset_; }

  void onMeasurement(const dvio::Measurement& m, dvio::Kernel& k) override {
    const auto* pr = dynamic_cast<const dvio::PressureReading*>(&m);
    if (pr == nullptr) return;
    ++received_;
    if (!std::isfinite(pr->pascal) || !(pr->pascal > 0.0)) {
      ++invalid_;
      return;
    }
    const dvio::State& s = k.state();
    // The DVL extrinsics: the estimated calibration variables when the DVL plugin registered them
    // (looked up each time: registration order between plugins is free), else the fixed values.
    const auto R_var = std::dynamic_pointer_cast<dvio::RotationVar>(s.calibrationVar(dvl_instance_ + ".R_DtoI"));
    const auto p_var = std::dynamic_pointer_cast<dvio::Vec3Var>(s.calibrationVar(dvl_instance_ + ".p_ID"));
    dvio::pressure::PressureModelInput in;
    in.R_ItoG = s.imu.q->R();
    in.p_I = s.imu.p->value();
    in.R_DtoI = R_var ? R_var->R() : q_DtoI_.toRotationMatrix();
    in.p_ID = p_var ? p_var->value() : p_ID_;
    in.p_DP = p_DP_;

    if (!have_reference_ && !takeReference(pr->pascal, in, k)) return;
    in.z_ref = z_ref_;

    const dvio::pressure::PressureModelOutput pred = dvio::pressure::evaluatePressure(in);
    // Jacobians at the first estimate of the IMU pose (FEJ, variable.hpp), the prediction (the
    // residual) at the current estimate.
    dvio::pressure::PressureModelInput in_fej = in;
    in_fej.R_ItoG = s.imu.q->fejR();
    in_fej.p_I = s.imu.p->fej();
    const dvio::pressure::PressureModelOutput out = dvio::pressure::evaluatePressure(in_fej);
    const bool use_R = R_var && R_var->inState(), use_p = p_var && p_var->inState();
    const int cols = 6 + (use_R ? 3 : 0) + (use_p ? 3 : 0);
    if (H_.cols() != cols) H_.resize(1, cols);  // changes only when a calibration variable appears
    vars_.clear();
    vars_.push_back(s.imu.q);
    vars_.push_back(s.imu.p);
    H_.block<1, 3>(0, 0) = out.H_theta;
    H_.block<1, 3>(0, 3) = out.H_p;
    int c = 6;
    if (use_R) {
      vars_.push_back(R_var);
      H_.block<1, 3>(0, c) = out.H_R_DtoI;
      c += 3;
    }
    if (use_p) {
      vars_.push_back(p_var);
      H_.block<1, 3>(0, c) = out.H_p_ID;
    }
    const double z = dvio::pressure::heightFromPressure(pr->pascal, p_ref_, density_, gravity_);
    r_(0) = z - pred.h;

    dvio::UpdateOptions opt;
    opt.who = instanceName();
    opt.chi2_multiplier = chi2_multiplier_;
    const dvio::UpdateResult res = k.update(vars_, H_, r_, R_noise_, opt);
    if (res.accepted)
      ++accepted_;
    else
      ++rejected_;
  }

  void finish(dvio::Kernel& k) override {
    const std::string& n = instanceName();
    k.report(n, "received", static_cast<double>(received_));
    k.report(n, "accepted", static_cast<double>(accepted_));
    k.report(n, "rejected", static_cast<double>(rejected_));
    k.report(n, "invalid", static_cast<double>(invalid_));
    if (have_reference_) k.report(n, "reference_pa", p_ref_);
  }

 private:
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
    log(k, dvio::LogLevel::Info,
        "reference pressure " + fmtNum(p_ref_, 1) + " Pa from the first " + std::to_string(ref_count_) +
            " samples (no initializer reference)");
    return false;  // the samples that made the reference carry no information beyond it
  }

  void log(dvio::Kernel& k, dvio::LogLevel level, const std::string& msg) const {
    if (k.logger().enabled(level)) k.logger().log(level, instanceName(), msg);
  }

  double sigma_ = 0.02, density_ = 1000.0, gravity_ = 9.80733, time_offset_ = 0.0, chi2_multiplier_ = -1.0;
  int reference_samples_ = 4;
  std::string dvl_instance_;
  Quat q_DtoI_ = Quat::Identity();
  Vec3 p_ID_ = Vec3::Zero(), p_DP_ = Vec3::Zero();

  bool have_reference_ = false;
  double p_ref_ = 0.0, z_ref_ = 0.0, ref_sum_pa_ = 0.0, ref_sum_z_ = 0.0;
  int ref_count_ = 0;

  std::vector<dvio::VariablePtr> vars_;
  Eigen::MatrixXd H_, R_noise_;
  Eigen::VectorXd r_;
  long received_ = 0, accepted_ = 0, rejected_ = 0, invalid_ = 0;
};

}  // namespace

DVIO_PLUGIN_EXPORT(PressurePlugin)
