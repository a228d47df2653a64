// Run-time plugin loading with Boost.DLL.  Search order: the config's plugin_path, then
// DVIO_PLUGIN_PATH, then the build tree, then the install prefix (lib/dvio/plugins next to the
// binary's prefix).  A library stays loaded while any object created from it lives: every plugin
// is handed out as a shared_ptr whose deleter holds the library.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dvio/plugin.hpp"

namespace boost::dll {
class shared_library;
}

namespace dvio {

struct PluginLibraryInfo {
  std::string name;  ///< from the file name dvio_<name>.so
  std::string path;
};

class PluginLoader {
 public:
  /// `config_dirs`: the config's plugin_path entries (searched first).
  explicit PluginLoader(std::vector<std::string> config_dirs = {});

  /// The folders searched, in order (existing or not).
  const std::vector<std::string>& searchPath() const { return dirs_; }

  /// Creates an instance of plugin `name`; InputError on: unknown plugin (where it looked and what
  /// it found), library without the factory symbol, ABI mismatch, exception in the constructor.
  std::shared_ptr<Plugin> create(const std::string& name);

  /// Loads a plugin from an explicit library path.
  std::shared_ptr<Plugin> createFromFile(const std::string& path, const std::string& name);

  /// Every dvio_*.so in the search path (the first of a name wins).
  std::vector<PluginLibraryInfo> discover() const;

  /// Library path for `name`, or "" when not found.
  std::string locate(const std::string& name) const;

  /// Built-in search folders (DVIO_PLUGIN_PATH, build tree, install prefix).
  static std::vector<std::string> defaultDirs();

 private:
  std::vector<std::string> dirs_;
  std::vector<std::pair<std::string, std::shared_ptr<boost::dll::shared_library>>> libs_;
};

}  // namespace dvio
