// A host program outside the dvio prefix, linked with the installed dvio::core: the installed runtime
// headers compile, and the loader finds the installed plugins with no environment variable.
#include <iostream>

#include "dvio/runtime/plugin_loader.hpp"
#include "dvio/version.hpp"

int main() {
  dvio::PluginLoader loader;
  std::cout << "sdk_abi " << DVIO_SDK_ABI_MAJOR << "\n";
  for (const auto& d : loader.searchPath()) std::cout << "dir " << d << "\n";
  for (const auto& p : loader.discover()) {
    auto plugin = loader.createFromFile(p.path, p.name);
    std::cout << "plugin " << p.name << " " << plugin->info().version << " " << p.path << "\n";
  }
  return 0;
}
