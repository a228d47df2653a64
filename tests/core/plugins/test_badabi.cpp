// Test-only plugin stamped with the previous SDK ABI major (4, dvio 3.x: before the const state,
// the kernel's passkey and Plugin::bind of dvio 4.0 changed the variables' and the plugin's virtual
// tables): the loader must refuse it.
#define DVIO_SDK_ABI_MAJOR 4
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
