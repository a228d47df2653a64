// Test-only initializer: the true state is at rest, level, at the origin; initializes after
// `after` seconds of IMU data.  With `stream` it also takes that stream, processed at stamp +
// time_shift, and reports how the kernel merged it with the IMU (the one time rule,
// stream_merger.hpp): init.max_time_error, the state's clock against the processing time;
// init.imu_behind_max / init.imu_behind_min, how far the last IMU sample lies behind it.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "dvio/plugin.hpp"

namespace {
class TestInit final : public dvio::Plugin, public dvio::Initializer {
 public:
  dvio::PluginInfo info() const override { return {"testinit", "1", "test initializer", {dvio::Role::Initializer}}; }
  void declare(dvio::ParamSchema& s) const override {
    s.add("after", 0.5, "s", "initialize after this much data");
    s.add("stream", "", "a measurement type to take during the initialization (empty: none)");
    s.add("time_shift", 0.0, "s", "processing time = stamp + time_shift");
  }
  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    after_ = p.get<double>("after");
    shift_ = p.get<double>("time_shift");
    if (!p.get<std::string>("stream").empty()) k.subscribe(*this, p.get<std::string>("stream"));
  }
  double processingTime(const dvio::Measurement& m) const override { return m.t + shift_; }
  void onMeasurement(const dvio::Measurement& m, dvio::Kernel& k) override {
    const double due = processingTime(m);
    max_time_error_ = std::max(max_time_error_, std::abs(k.state().time - due));
    behind_max_ = std::max(behind_max_, due - last_);
    behind_min_ = std::min(behind_min_, due - last_);
    k.report("init", "max_time_error", max_time_error_);
    k.report("init", "imu_behind_max", behind_max_);
    k.report("init", "imu_behind_min", behind_min_);
  }
  dvio::Initializer* asInitializer() override { return this; }
  void addImu(const dvio::ImuSample& s) override {
    if (first_ < 0) first_ = s.t;
    last_ = s.t;
  }
  std::optional<dvio::InitialState> tryInitialize() override {
    if (first_ < 0 || last_ - first_ < after_) return std::nullopt;
    dvio::InitialState st;
    st.t = last_;
    st.P = Eigen::Matrix<double, 15, 15>::Identity() * 1e-10;
    st.method = "test";
    return st;
  }

 private:
  double after_ = 0.5, first_ = -1.0, last_ = -1.0, shift_ = 0.0, max_time_error_ = 0.0;
  double behind_max_ = -std::numeric_limits<double>::infinity(), behind_min_ = std::numeric_limits<double>::infinity();
};
}  // namespace

DVIO_PLUGIN_EXPORT(TestInit)
