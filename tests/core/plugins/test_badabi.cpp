// Test-only plugin stamped with the previous SDK ABI major (2, before the first estimates of
// dvio 2.0 changed every variable's layout): the loader must refuse it.
#define DVIO_SDK_ABI_MAJOR 2
#include "dvio/plugin.hpp"

namespace {
class BadAbi final : public dvio::Plugin {
 public:
  dvio::PluginInfo info() const override { return {"badabi", "1", "wrong ABI", {dvio::Role::SensorUpdate}}; }
  void declare(dvio::ParamSchema&) const override {}
  void configure(const dvio::Params&, dvio::Kernel&) override {}
};
}  // namespace

DVIO_PLUGIN_EXPORT(BadAbi)
