// Helpers of the plugin tests on top of the SDK's test tools (dvio/testing/): load a plugin from
// the build tree by name, and the parameters of an instance.  The kernel a plugin test runs
// against is dvio::testing::TestKernel, i.e. the production filter core.
#pragma once

#include <map>
#include <string>

#include "dvio/params.hpp"
#include "dvio/plugin.hpp"
#include "dvio/testing/numeric_jacobian.hpp"
#include "dvio/testing/test_kernel.hpp"

namespace dvio::test {

using dvio::testing::CapturingLogger;
using dvio::testing::LoadedPlugin;
using dvio::testing::TestKernel;

/// The plugin `name` of this build tree (DVIO_BUILD_PLUGIN_DIR/dvio_<name>.so).
inline LoadedPlugin loadPlugin(const std::string& name) {
  return dvio::testing::loadPlugin(std::string(DVIO_BUILD_PLUGIN_DIR) + "/dvio_" + name + ".so");
}

using dvio::testing::makeParams;

}  // namespace dvio::test
