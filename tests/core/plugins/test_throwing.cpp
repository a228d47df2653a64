// Test-only plugin whose constructor throws.
#include <stdexcept>

#include "dvio/plugin.hpp"

namespace {
class Throwing final : public dvio::Plugin {
 public:
  Throwing() { throw std::runtime_error("the sensor driver is missing"); }
  dvio::PluginInfo info() const override { return {"throwing", "1", "throws", {dvio::Role::SensorUpdate}}; }
  void declare(dvio::ParamSchema&) const override {}
  void configure(const dvio::Params&, dvio::Kernel&) override {}
};
}  // namespace

DVIO_PLUGIN_EXPORT(Throwing)
