// The run's IMU figures: noise densities, turn-on biases and ranges, each from the config, else
// the recording's meta.yaml, else a built-in default, and the setup report line saying which.
#include <fmt/format.h>

#include "dvio/runtime/estimator.hpp"

namespace dvio {

ImuNoise Estimator::resolveImuNoise() {
  // The config's `imu:` where it sets a figure, else the dataset's (meta.yaml `noise:`; a source
  // that records no keys, like the simulator, gives all of them), else the built-in default.
  ImuNoise noise = meta_.imu_noise;
  const auto& given = meta_.given;
  struct Figure {
    const char* key;
    double ImuNoise::*value;
    const char* unit;
  };
  for (const Figure& f : {Figure{"gyro_noise", &ImuNoise::gyro_noise, "rad/s/sqrt(Hz)"},
                          Figure{"accel_noise", &ImuNoise::accel_noise, "m/s^2/sqrt(Hz)"},
                          Figure{"gyro_walk", &ImuNoise::gyro_walk, "rad/s^2/sqrt(Hz)"},
                          Figure{"accel_walk", &ImuNoise::accel_walk, "m/s^3/sqrt(Hz)"}}) {
    std::string from;
    if (const auto c = cfg_.imu_given.find(f.key); c != cfg_.imu_given.end()) {
      noise.*f.value = cfg_.imu.*f.value;
      from = "config " + c->second;
    } else if (const auto g = given.find(std::string("noise.") + f.key); g != given.end()) {
      from = "dataset " + g->second;
    } else if (given.empty()) {
      from = "dataset " + source_->uri();
    } else {
      from = fmt::format("built-in default: the dataset does not give noise.{}", f.key);
      log_.log(LogLevel::Warn, "kernel", fmt::format("imu.{}: {}; set it in meta.yaml or the config's imu:", f.key, from));
    }
    if (!(noise.*f.value > 0.0))
      log_.log(LogLevel::Warn, "kernel",
               fmt::format("imu.{} is 0 ({}): the filter takes the IMU for perfect; set the config's imu.{}", f.key,
                           from, f.key));
    setup_.push_back(fmt::format("imu.{} = {:g} {} ({})", f.key, noise.*f.value, f.unit, from));
  }
  // Plugins read the run's figures from meta().imu_noise (the initializer's static test scales with them).
  meta_.imu_noise = noise;
  return noise;
}

void Estimator::resolveImuBias() {
  // The turn-on bias is what the initializer's bias prior and initial covariance need (a FOG's
  // 1e-7 rad/s is not a MEMS unit's 1e-2): the config's figure, else the dataset's, else the
  // initializer's own default (its sigma_bg / sigma_ba), which it says.
  struct Figure {
    const char* key;
    double cfg;
    double DatasetMeta::*value;
    const char* unit;
  };
  for (const Figure& f : {Figure{"gyro_bias", cfg_.imu_gyro_bias, &DatasetMeta::imu_gyro_bias, "rad/s"},
                          Figure{"accel_bias", cfg_.imu_accel_bias, &DatasetMeta::imu_accel_bias, "m/s^2"}}) {
    if (const auto c = cfg_.imu_given.find(f.key); c != cfg_.imu_given.end()) {
      meta_.*f.value = f.cfg;
      setup_.push_back(fmt::format("imu.{} = {:g} {} turn-on bias (config {})", f.key, f.cfg, f.unit, c->second));
    } else if (meta_.*f.value > 0.0) {
      const auto g = meta_.given.find(std::string("noise.") + f.key);
      setup_.push_back(fmt::format("imu.{} = {:g} {} turn-on bias (dataset {})", f.key, meta_.*f.value, f.unit,
                                   g != meta_.given.end() ? g->second : source_->uri()));
    }
  }
}

void Estimator::adoptMeasuredImuNoise(const InitialState& st) {
  // The scatter the initializer measured over its window (first differences: the white noise of
  // the readings, vibration included) against the densities the run was given.  A vibrating rig
  // (rotors, thrusters) shows many times its data sheet's figure; a filter that keeps the data
  // sheet's then trusts every IMU step too much and rejects the sensors that disagree with it.
  const auto g = st.references.find("imu_gyro_density_measured");
  const auto a = st.references.find("imu_accel_density_measured");
  const auto w = st.references.find("imu_scatter_window_s");
  if (g == st.references.end() || a == st.references.end()) return;
  constexpr double kSeveral = 3.0;  // "several times": well beyond the estimate's own scatter
  ImuNoise noise = filter_->propagator().noise();
  bool changed = false;
  struct Figure {
    const char* key;
    double ImuNoise::*value;
    double measured;
    const char* unit;
  };
  for (const Figure& f : {Figure{"gyro_noise", &ImuNoise::gyro_noise, g->second, "rad/s/sqrt(Hz)"},
                          Figure{"accel_noise", &ImuNoise::accel_noise, a->second, "m/s^2/sqrt(Hz)"}}) {
    const double configured = noise.*f.value;
    const bool large = f.measured > kSeveral * configured;
    const bool use = large && cfg_.imu_noise_from_data;
    setup_.push_back(fmt::format("imu.{}: configured {:g}, measured {:g} {} over the initializer's {:.1f} s window "
                                 "({:.1f}x); {} used{}",
                                 f.key, configured, f.measured, f.unit, w != st.references.end() ? w->second : 0.0,
                                 configured > 0 ? f.measured / configured : 0.0, use ? "measured" : "configured",
                                 large && !use ? " (imu.noise_from_data: false)" : ""));
    if (!large) continue;
    const std::string msg =
        fmt::format("imu.{}: the IMU scatters {:.1f}x more than its configured density ({:g} measured, {:g} "
                    "configured {}): vibration or a data-sheet figure; {}",
                    f.key, f.measured / configured, f.measured, configured, f.unit,
                    use ? "the measured figure is used (imu.noise_from_data: false keeps the configured one)"
                        : "the configured figure is kept (imu.noise_from_data: false)");
    log_.log(LogLevel::Warn, "kernel", msg);
    warnings_.push_back("kernel: " + msg);
    if (use) {
      noise.*f.value = f.measured;
      changed = true;
    }
  }
  if (changed) {
    filter_->setImuNoise(noise);
    meta_.imu_noise = noise;
  }
}

ImuLimits Estimator::resolveImuLimits(std::vector<std::string>& lines) {
  // The config's imu.gyro_range / imu.accel_range where set, else the dataset's meta.yaml limits:,
  // else the built-in full scale of a typical MEMS unit (docs/reliability.md).
  ImuLimits lim = cfg_.imu_limits;
  struct Range {
    const char* key;
    double ImuLimits::*value;
    double meta;
    const char* unit;
  };
  for (const Range& r : {Range{"gyro_range", &ImuLimits::gyro_range, meta_.imu_gyro_range, "rad/s"},
                         Range{"accel_range", &ImuLimits::accel_range, meta_.imu_accel_range, "m/s^2"}}) {
    std::string from;
    if (const auto c = cfg_.imu_given.find(r.key); c != cfg_.imu_given.end()) {
      from = "config " + c->second;
    } else if (r.meta > 0.0) {
      lim.*r.value = r.meta;
      const auto g = meta_.given.find(std::string("limits.") + r.key);
      from = "dataset " + (g != meta_.given.end() ? g->second : source_->uri());
    } else {
      from = "built-in default, a typical MEMS unit's full scale";
    }
    lines.push_back(fmt::format("imu.{} = {:g} {} per axis ({})", r.key, lim.*r.value, r.unit, from));
  }
  return lim;
}

void Estimator::resolveFirstEstimates() {
  filter_->setFirstEstimateJacobians(cfg_.filter.fej);
  setup_.push_back(cfg_.filter.fej ? "filter.fej = true (first-estimate Jacobians)"
                                   : "filter.fej = false (Jacobians at the current estimate)");
}

}  // namespace dvio
