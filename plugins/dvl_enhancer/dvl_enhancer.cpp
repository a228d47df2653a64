// dvl_enhancer: the DVL-aided feature enhancement of paper §IV (feature-refiner role).
//
// It subscribes to the DVL beam ranges ("dvl_beams") and keeps the last `buffer_seconds` of 4-point
// clouds (range_i · dir_i in the DVL frame, meta.yaml's beam geometry).  The visual MSCKF hands it
// every triangulated feature before the feature's update (Kernel::featureRefiners()); for each it
// picks the anchor frame, tries the `clouds` clouds nearest in time to the anchor with Algorithm 1
// (Eq. 9 pose interpolation, σ_z hole test, point-in-polygon) and, with the first cloud that bounds
// the feature, moves it along the anchor bearing to the depth interpolated by the inverse bilinear
// map of Eq. 10.  Enhanced and plain features both go to the update (§IV.B).  The math lives in
// enhancer_geometry.hpp / feature_enhancer.hpp (unit-tested in tests/plugins_enhancer).
//
// Note to the visual MSCKF (plugins/visual_msckf): the anchor is chosen here from
// FeatureEstimate::observations (the measurements the update uses, keyed by clone time) with the
// same nearest-to-the-optical-axis rule as the triangulation; FeatureEstimate::anchor_time is not
// relied on.  No change to roles.hpp was needed.
#include <array>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <memory>
#include <sstream>
#include <string>

#include "dvio/log.hpp"
#include "dvio/error.hpp"
#include "dvio/kernel.hpp"
#include "dvio/plugin.hpp"
#include "dvio/sensor_plugin.hpp"
#include "feature_enhancer.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;
namespace en = dvio::enhancer;

using dvio::fmtNum;

class DvlEnhancerPlugin final : public dvio::SensorPlugin, public dvio::FeatureRefiner {
 public:
  DvlEnhancerPlugin()
      : SensorPlugin({"dvl_enhancer", "1.0.0",
                      "DVL-aided feature enhancement (paper Sec. IV, Algorithm 1, Eq. 9-10): feature depth from the "
                      "DVL beam cloud",
                      {dvio::Role::FeatureRefiner}}) {}

  void declare(dvio::ParamSchema& s) const override {
    s.add("clouds", 4, "", "m: DVL clouds nearest in time to the anchor frame that are tried (Sec. IV.A)");
    s.add("buffer_seconds", 10.0, "s", "how long DVL clouds are kept");
    s.add("sigma_z", 0.2, "m", "a cloud whose 4 global z values have a larger standard deviation is rejected (ice hole)");
    s.add("interpolation", "inverse_depth",
          "quantity interpolated over the cloud quadrilateral: inverse_depth (exact on planar patches) or depth (the paper's wording)",
          {"inverse_depth", "depth"});
    s.add("time_offset", 0.0, "s",
          "DVL time offset t_d (t_IMU = t_DVL + t_d) when not estimated; when not given, meta.yaml time_offsets.dvl");
    s.add("dvl_frame", "dvl",
          "sensor frame of the DVL whose extrinsic and time offset are used: estimated ones when a plugin "
          "estimates them (dvl_velocity's frame), else meta.yaml's");
    s.add("camera_frame", "cam",
          "sensor frame of the camera whose extrinsic is used: the estimated one when a plugin estimates it "
          "(visual_msckf's frame), else meta.yaml's imu_T_cam");
    s.add("depth_log", "",
          "CSV file of every feature considered: id, anchor time, u, v, z_b, z_a, verdict (empty: off)");
    // Physically sensible ranges (issue 17); values outside are file:line errors.
    s.range("clouds", 1.0, 100.0);
    s.range("buffer_seconds", 0.1, 3600.0);
    s.range("sigma_z", 0.0001, 100.0);
    s.range("time_offset", -60.0, 60.0);
  }

  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    // Every rejected value names the file, line and key (Params::invalid and its checks).
    en::EnhancerOptions o;
    o.clouds = p.atLeast("clouds", 1);
    o.buffer_seconds = p.positive("buffer_seconds");
    o.match.sigma_z = p.positive("sigma_z");
    o.match.interpolation = p.get<std::string>("interpolation") == "depth" ? en::DepthInterpolation::Depth
                                                                           : en::DepthInterpolation::InverseDepth;
    enhancer_.setOptions(o);

    const auto& meta = k.meta();
    td_given_ = p.given("time_offset");
    time_offset_ = td_given_ ? p.finite("time_offset") : meta.time_offset_dvl;
    if (!std::isfinite(time_offset_))
      throw p.invalid("time_offset", "is not given and meta.yaml's time_offsets.dvl is not a finite number of seconds");
    dvl_frame_ = p.get<std::string>("dvl_frame");
    cam_frame_ = p.get<std::string>("camera_frame");
    for (size_t i = 0; i < 4; ++i) {
      beam_dirs_[i] = meta.dvl.beam_dirs[i];
      if (!(beam_dirs_[i].norm() > 1e-9) || !beam_dirs_[i].allFinite())
        throw dvio::InputError("meta.yaml: dvl beam direction " + std::to_string(i + 1) +
                               " is zero or not finite (needed by " + instanceName() + ").");
    }
    fixed_.imu_T_dvl = {meta.imu_T_dvl.R(), meta.imu_T_dvl.p};
    fixed_.imu_T_cam = {meta.imu_T_cam.R(), meta.imu_T_cam.p};

    const std::string log_path = p.get<std::string>("depth_log");
    if (!log_path.empty()) {
      depth_log_ = std::make_unique<std::ofstream>(log_path, std::ios::trunc);
      if (!*depth_log_)
        throw p.invalid("depth_log", "names '" + log_path + "', which cannot be opened for writing");
      *depth_log_ << "id,anchor_time,u,v,z_b,z_a,verdict\n" << std::setprecision(10);
    }
    k.subscribe(*this, dvio::mtype::kDvlBeams);
    log(k, dvio::LogLevel::Info,
        "configured: m = " + std::to_string(o.clouds) + " clouds, buffer " + fmtNum(o.buffer_seconds, 1) +
            " s, sigma_z " + fmtNum(o.match.sigma_z) + " m, " + p.get<std::string>("interpolation") +
            " interpolation, t_d " + fmtNum(time_offset_) + " s");
  }

  /// The DVL and camera calibration other plugins estimate, bound once by what it is (the sensor
  /// frame's extrinsic, time offset): an empty reference takes the fixed value (config or
  /// meta.yaml), a variable of another type is an error at start.
  void bind(dvio::Kernel& k) override {
    using K = dvio::CalibrationKind;
    dvl_R_ = k.bindCalibration<dvio::RotationVar>(*this, {K::ExtrinsicRotation, dvl_frame_});
    dvl_p_ = k.bindCalibration<dvio::Vec3Var>(*this, {K::ExtrinsicTranslation, dvl_frame_});
    dvl_td_ = k.bindCalibration<dvio::ScalarVar>(*this, {K::TimeOffset, dvl_frame_});
    cam_R_ = k.bindCalibration<dvio::RotationVar>(*this, {K::ExtrinsicRotation, cam_frame_});
    cam_p_ = k.bindCalibration<dvio::Vec3Var>(*this, {K::ExtrinsicTranslation, cam_frame_});
  }

  double processingTime(const dvio::Measurement& m) const override { return m.t + timeOffset(); }

  void onMeasurement(const dvio::Measurement& m, dvio::Kernel& k) override {
    const dvio::DvlBeamRanges& b = as<dvio::DvlBeamRanges>(m);
    adoptInitialTimeOffset(k);
    const auto cloud = en::cloudFromRanges(m.t + timeOffset(), b.range, beam_dirs_);
    if (cloud)
      enhancer_.addCloud(*cloud);
    else
      enhancer_.countIncompleteCloud();
  }

  bool refine(dvio::FeatureEstimate& f, const dvio::State& s, const dvio::Kernel& k) override {
    adoptInitialTimeOffset(k);
    en::EnhancerExtrinsics ext = fixed_;
    if (dvl_R_) ext.imu_T_dvl.R = dvl_R_->R();
    if (dvl_p_) ext.imu_T_dvl.p = dvl_p_->value();
    if (cam_R_) ext.imu_T_cam.R = cam_R_->R();
    if (cam_p_) ext.imu_T_cam.p = cam_p_->value();
    const en::FeatureResult r = enhancer_.refine(f, s, ext, instanceName());
    if (depth_log_)
      *depth_log_ << f.id << ',' << r.anchor_time << ',' << r.uv.x() << ',' << r.uv.y() << ',' << r.z_b << ','
                  << r.z_a << ',' << en::toString(r.verdict) << '\n';
    return r.verdict == en::FeatureVerdict::Enhanced;
  }

  dvio::FeatureRefiner* asFeatureRefiner() override { return this; }

 private:
  /// finish(): the enhancer's statistics (feature_enhancer.hpp) and a summary line.
  void summarize(dvio::Kernel& k) override {
    const en::EnhancerStatistics& st = enhancer_.statistics();
    const double frac = st.features ? static_cast<double>(st.enhanced) / static_cast<double>(st.features) : 0.0;
    const double mean_dz = st.enhanced ? st.sum_abs_depth_change / static_cast<double>(st.enhanced) : 0.0;
    report(k, "clouds", static_cast<double>(st.clouds_received));
    report(k, "clouds_incomplete", static_cast<double>(st.clouds_incomplete));
    report(k, "features", static_cast<double>(st.features));
    report(k, "enhanced", static_cast<double>(st.enhanced));
    report(k, "fraction_enhanced", frac);
    report(k, "mean_abs_depth_change_m", mean_dz);
    report(k, "not_bounded", static_cast<double>(st.not_bounded));
    report(k, "outside_clone_span", static_cast<double>(st.outside_span));
    report(k, "hole_rejected", static_cast<double>(st.hole));
    report(k, "cloud_trials_hole", static_cast<double>(st.cloud_holes));
    if (depth_log_) depth_log_->flush();
    log(k, dvio::LogLevel::Info,
        "enhanced " + std::to_string(st.enhanced) + " of " + std::to_string(st.features) + " features (" +
            fmtNum(100.0 * frac, 1) + " %), mean |depth change| " + fmtNum(mean_dz) + " m");
  }

  double timeOffset() const { return dvl_td_ ? dvl_td_->value()(0) : time_offset_; }

  /// One DVL clock: the offset the initializer used (meta.yaml's or its search's) unless given
  /// here, taken once after the initialization (which comes after bind()).
  void adoptInitialTimeOffset(const dvio::Kernel& k) {
    if (td_adopted_ || td_given_ || k.initialState() == nullptr) return;
    td_adopted_ = true;
    const auto it = k.initialState()->references.find("time_offset." + dvl_frame_);
    if (it != k.initialState()->references.end()) time_offset_ = it->second;
  }

  en::FeatureEnhancer enhancer_;
  std::array<Vec3, 4> beam_dirs_{};
  en::EnhancerExtrinsics fixed_;
  double time_offset_ = 0.0;
  bool td_given_ = false, td_adopted_ = false;
  std::string dvl_frame_ = "dvl", cam_frame_ = "cam";
  dvio::CalibrationRef<dvio::RotationVar> dvl_R_, cam_R_;
  dvio::CalibrationRef<dvio::Vec3Var> dvl_p_, cam_p_;
  dvio::CalibrationRef<dvio::ScalarVar> dvl_td_;  ///< may be registered at the initialization (a searched offset)
  std::unique_ptr<std::ofstream> depth_log_;
};

}  // namespace

DVIO_PLUGIN_EXPORT(DvlEnhancerPlugin)
