// Test-only plugin: loads, declares parameters, subscribes, checks the kernel propagated to the
// processing time, and reports what it received.
#include <cmath>

#include "dvio/error.hpp"
#include "dvio/plugin.hpp"

namespace {
class TestSensor final : public dvio::Plugin {
 public:
  dvio::PluginInfo info() const override {
    return {"testsensor", "9.8.7", "test-only plugin for the loader tests", {dvio::Role::SensorUpdate}};
  }
  void declare(dvio::ParamSchema& s) const override {
    s.add("gain", 2.0, "-", "a test parameter");
    s.add("time_shift", 0.0, "s", "processing time = stamp + time_shift");
    s.add("stream", "dvl", "measurement type to subscribe to");
    s.add("also", "", "a second measurement type to subscribe to (empty: none)");
    s.add("fail_at", -1.0, "s", "fail the run (RunError) at the first measurement at or after this time; < 0: never");
  }
  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    gain_ = p.get<double>("gain");
    shift_ = p.get<double>("time_shift");
    fail_at_ = p.get<double>("fail_at");
    k.subscribe(*this, p.get<std::string>("stream"));
    if (!p.get<std::string>("also").empty()) k.subscribe(*this, p.get<std::string>("also"));
  }
  double processingTime(const dvio::Measurement& m) const override { return m.t + shift_; }
  void onMeasurement(const dvio::Measurement& m, dvio::Kernel& k) override {
    if (fail_at_ >= 0.0 && m.t >= fail_at_) throw dvio::RunError(m.t, "test failure");
    ++count_;
    max_dt_ = std::max(max_dt_, std::abs(k.state().time - processingTime(m)));
    if (m.t < last_) ++out_of_order_;
    last_ = m.t;
  }
  void finish(dvio::Kernel& k) override {
    k.report(instanceName(), "count", count_);
    k.report(instanceName(), "gain_times_count", gain_ * count_);
    k.report(instanceName(), "max_time_error", max_dt_);
    k.report(instanceName(), "out_of_order", out_of_order_);
  }

 private:
  double gain_ = 0.0, shift_ = 0.0, max_dt_ = 0.0, last_ = -1e300, fail_at_ = -1.0;
  int count_ = 0, out_of_order_ = 0;
};
}  // namespace

DVIO_PLUGIN_EXPORT(TestSensor)
