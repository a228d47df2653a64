// Test-only plugin: loads, declares parameters, subscribes, counts what it receives.
#include "dvio/plugin.hpp"

namespace {
class TestSensor final : public dvio::Plugin {
 public:
  dvio::PluginInfo info() const override {
    return {"testsensor", "9.8.7", "test-only plugin for the loader tests", {dvio::Role::SensorUpdate}};
  }
  void declare(dvio::ParamSchema& s) const override { s.add("gain", 2.0, "-", "a test parameter"); }
  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    gain_ = p.get<double>("gain");
    k.subscribe(*this, "dvl");
  }
  void onMeasurement(const dvio::Measurement&, dvio::Kernel& k) override {
    ++count_;
    k.report(instanceName(), "gain_times_count", gain_ * count_);
  }

 private:
  double gain_ = 0.0;
  int count_ = 0;
};
}  // namespace

DVIO_PLUGIN_EXPORT(TestSensor)
