// heading: a third-party sensor-update plugin, as a template for your own (docs/plugin-guide.md).
//
// It shows the four things every sensor plugin does:
//   1. declare() its parameters (name, type, default, unit, one line) — `dvio plugins --describe heading`;
//   2. define a new measurement type ("heading") and register the reader of its file (heading.csv);
//   3. subscribe to the stream in configure();
//   4. in onMeasurement(), hand the kernel a residual, a Jacobian and a noise (Kernel::update, the
//      paper's generic EKF update of §III, with its chi-square gate); the model and its Jacobian are
//      in heading_model.hpp and checked against central differences in tests/.
// It derives from dvio::SensorPlugin (dvio/sensor_plugin.hpp), which carries its info, its counters
// and their report at the end of the run, and the cast of a measurement to its type.
// It includes SDK headers only and never touches the covariance itself (it cannot: the state is
// const, dvio 4.0).  It owns nothing and uses no other plugin's calibration, so it needs no bind()
// (the second phase of the life cycle, configure -> bind -> onMeasurement -> finish): a plugin
// that reads, say, the DVL extrinsic another plugin estimates binds it there,
//   R_ = k.bindCalibration<dvio::RotationVar>(*this, {dvio::CalibrationKind::ExtrinsicRotation, "dvl"});
#include <cmath>
#include <string>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/kernel.hpp"
#include "dvio/plugin.hpp"
#include "dvio/sensor_plugin.hpp"
#include "heading_model.hpp"

namespace {

class HeadingPlugin final : public dvio::SensorPlugin {
 public:
  HeadingPlugin()
      : SensorPlugin({"heading", "1.0.0", "AHRS/compass yaw update from heading.csv (t, yaw in rad); the SDK template",
                      {dvio::Role::SensorUpdate}}) {}

  void declare(dvio::ParamSchema& s) const override {
    s.add("sigma", 0.01, "rad", "yaw noise (1 sigma)");
    s.add("yaw_offset", 0.0, "rad", "z = yaw(R_ItoG) + yaw_offset: heading of G's x axis in the sensor's reference");
    s.add("time_offset", 0.0, "s", "heading clock offset t_d (t_IMU = t_heading + t_d)");
    s.add("gate", true, "apply the chi-square gate to each update");
    s.add("chi2_percentile", -1.0, "", "gate percentile in (0, 1), e.g. 0.95; negative: filter.chi2_percentile");
    s.add("chi2_multiplier", -1.0, "", "gate threshold = multiplier * quantile; negative: filter.chi2_multiplier");
    s.add("required", true, "heading.csv must be in the dataset folder (false: an empty stream when it is not)");
    // Physically sensible ranges (issue 17); values outside are file:line errors.
    s.range("sigma", 1e-6, 3.2);
    s.range("yaw_offset", -6.3, 6.3);
    s.range("time_offset", -60.0, 60.0);
    s.range("chi2_percentile", -1.0, 0.999999999);
    s.range("chi2_multiplier", -1.0, 1000.0);
  }

  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    // A rejected value names the file, line and key: p.positive("sigma") and the other checks of
    // dvio::Params, or p.invalid(name, "must ...") for a rule of your own.
    sigma_ = p.positive("sigma");
    yaw_offset_ = p.finite("yaw_offset");
    time_offset_ = p.finite("time_offset");
    options_.gate = p.get<bool>("gate");
    options_.chi2_percentile = p.get<double>("chi2_percentile");
    options_.chi2_multiplier = p.get<double>("chi2_multiplier");
    options_.who = instanceName();
    if (options_.chi2_percentile >= 1.0 || options_.chi2_percentile == 0.0 || std::isnan(options_.chi2_percentile))
      throw p.invalid("chi2_percentile", "must be in (0, 1), or negative for filter.chi2_percentile (got " +
                                             std::to_string(options_.chi2_percentile) + ")");
    if (options_.chi2_multiplier == 0.0 || std::isnan(options_.chi2_multiplier))
      throw p.invalid("chi2_multiplier", "must be positive, or negative for filter.chi2_multiplier (got " +
                                             std::to_string(options_.chi2_multiplier) + ")");

    // The new measurement type: after every plugin is configured the kernel opens a streaming
    // reader on heading.csv in the source's folder (a dataset folder, an EuRoC folder, a bag's
    // folder) and dispatches the rows to the subscribers of "heading" in time order, reading the
    // file as it goes.
    dvio::MeasurementReader reader;
    reader.type = heading::kType;
    reader.file = heading::kFile;
    reader.required = p.get<bool>("required");
    reader.open = [](const std::string& path, const dvio::DatasetMeta&) -> dvio::StreamReaderPtr {
      return std::make_unique<heading::HeadingCsvReader>(path);
    };
    k.registerReader(reader);
    k.subscribe(*this, heading::kType);

    // Sized once: onMeasurement allocates nothing.
    lin_.reset(1);  // sized once: onMeasurement() does not allocate
    log(k, dvio::LogLevel::Info,
        "configured: sigma " + std::to_string(sigma_) + " rad, yaw offset " + std::to_string(yaw_offset_) +
            " rad, time offset " + std::to_string(time_offset_) + " s");
  }

  double processingTime(const dvio::Measurement& m) const override { return m.t + time_offset_; }

  void onMeasurement(const dvio::Measurement& m, dvio::Kernel& k) override {
    // The measurement as this plugin's type (another class on the stream is an error naming both).
    const heading::HeadingMeasurement& z = as<heading::HeadingMeasurement>(m);
    ++counts_.received;
    const dvio::State& s = k.state();
    const heading::HeadingUpdate u = heading::headingUpdate(s.imu.R_ItoG(), z.yaw, yaw_offset_);
    if (!u.observable) {
      ++unobservable_;
      return;
    }
    // The Jacobian at the kernel's first estimate of the attitude (FEJ; equal to the current
    // estimate with filter.fej: false), the residual at the current estimate.
    lin_.reset(1);
    lin_.add(s.imu.q, heading::yawJacobian(s.imu.q->fejR()));  // the only block with a non-zero Jacobian
    lin_.residual()(0) = u.residual;
    lin_.noise()(0, 0) = sigma_ * sigma_;
    if (counts_.count(k.update(lin_, options_))) sum_r2_ += u.residual * u.residual;
  }

 private:
  /// finish() reports the counters (received, accepted, rejected, unobservable), then this.
  void summarize(dvio::Kernel& k) override {
    if (counts_.accepted > 0) report(k, "rms_residual_rad", std::sqrt(sum_r2_ / static_cast<double>(counts_.accepted)));
  }

  double sigma_ = 0.01, yaw_offset_ = 0.0, time_offset_ = 0.0;
  dvio::UpdateOptions options_;
  dvio::Linearization lin_;  ///< H bound to its variables, r, R
  UpdateCounts counts_{*this};                   ///< received, accepted, rejected
  Counter unobservable_{*this, "unobservable"};  ///< attitudes whose yaw is not defined
  double sum_r2_ = 0.0;
};

}  // namespace

DVIO_PLUGIN_EXPORT(HeadingPlugin)
