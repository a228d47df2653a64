#include "dvio/runtime/plugin_loader.hpp"

// Boost.DLL with std::filesystem (BOOST_DLL_USE_STD_FS, set on dvio::sdk) needs these first.
#include <string>
#include <vector>
// clang-format off
#include <boost/dll/shared_library.hpp>
#include <boost/dll/runtime_symbol_info.hpp>
// clang-format on
#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>

#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/version.hpp"

namespace fs = std::filesystem;

namespace dvio {

namespace {
std::string libraryFileName(const std::string& name) { return "dvio_" + name + ".so"; }

void splitPathList(const char* s, std::vector<std::string>& out) {
  if (!s) return;
  std::string cur;
  for (const char* c = s;; ++c) {
    if (*c == ':' || *c == '\0') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
      if (*c == '\0') break;
    } else {
      cur.push_back(*c);
    }
  }
}

// Where this copy of libdvio_core was loaded from (empty when the system cannot tell).
fs::path thisLibrary() {
  std::error_code ec;
  const fs::path self = boost::dll::this_line_location(ec);
  return ec ? fs::path() : self.lexically_normal();
}

// True when this copy of libdvio_core is the build-tree one (DVIO_CORE_BUILD_FILE, set by
// core/CMakeLists.txt): only then is the build tree's plugin folder searched, so an installed dvio
// never picks up the plugins of the tree it was installed from.
bool isBuildTreeLibrary(const fs::path& self) {
#ifdef DVIO_CORE_BUILD_FILE
  if (self.empty()) return true;  // cannot tell: keep the documented search order
  std::error_code ec;
  const bool same = fs::equivalent(self, fs::path(DVIO_CORE_BUILD_FILE), ec);
  return ec ? false : same;
#else
  (void)self;
  return true;
#endif
}
}  // namespace

std::vector<std::string> PluginLoader::defaultDirs() {
  std::vector<std::string> d;
  splitPathList(std::getenv("DVIO_PLUGIN_PATH"), d);
  const fs::path self = thisLibrary();
  const bool build_tree = isBuildTreeLibrary(self);
#ifdef DVIO_BUILD_PLUGIN_DIR
  if (build_tree) d.push_back(DVIO_BUILD_PLUGIN_DIR);
#endif
  // Install prefix: <prefix>/bin/dvio -> <prefix>/lib/dvio/plugins (found from the binary's location,
  // so an installed dvio needs no environment variable).
  std::error_code ec;
  fs::path exe = boost::dll::program_location(ec);
  if (!ec) {
    const fs::path prefix = exe.parent_path().parent_path();
#ifdef DVIO_INSTALL_PLUGIN_DIR
    d.push_back((prefix / DVIO_INSTALL_PLUGIN_DIR).lexically_normal().string());
#endif
  }
#if defined(DVIO_INSTALL_PLUGIN_DIR) && defined(DVIO_INSTALL_LIBDIR)
  // An installed library also finds the plugins of its own prefix (<prefix>/lib/libdvio_core.so ->
  // <prefix>/lib/dvio/plugins), so a host program living outside the prefix needs no variable either.
  if (!build_tree && !self.empty()) {
    fs::path prefix = self.parent_path();
    for (const auto& part : fs::path(DVIO_INSTALL_LIBDIR)) {
      (void)part;
      prefix = prefix.parent_path();
    }
    d.push_back((prefix / DVIO_INSTALL_PLUGIN_DIR).lexically_normal().string());
  }
#endif
  return d;
}

PluginLoader::PluginLoader(std::vector<std::string> config_dirs) : dirs_(std::move(config_dirs)) {
  for (auto& d : defaultDirs())
    if (std::find(dirs_.begin(), dirs_.end(), d) == dirs_.end()) dirs_.push_back(d);
}

std::string PluginLoader::locate(const std::string& name) const {
  for (const auto& d : dirs_) {
    const fs::path p = fs::path(d) / libraryFileName(name);
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

std::vector<PluginLibraryInfo> PluginLoader::discover() const {
  std::vector<PluginLibraryInfo> out;
  for (const auto& d : dirs_) {
    std::error_code ec;
    if (!fs::is_directory(d, ec)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(d, ec)) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      const std::string fn = f.filename().string();
      if (fn.size() <= 8 || fn.rfind("dvio_", 0) != 0 || f.extension() != ".so") continue;
      const std::string name = fn.substr(5, fn.size() - 5 - 3);
      bool dup = false;
      for (const auto& o : out) dup = dup || o.name == name;
      if (!dup) out.push_back({name, f.string()});
    }
  }
  return out;
}

std::shared_ptr<Plugin> PluginLoader::create(const std::string& name) {
  const std::string path = locate(name);
  if (path.empty()) {
    std::string looked, found;
    std::vector<std::string> names;
    for (const auto& d : dirs_) looked += (looked.empty() ? "" : ", ") + d;
    for (const auto& p : discover()) {
      found += (found.empty() ? "" : ", ") + p.name;
      names.push_back(p.name);
    }
    // A misspelt name ("dvl_velocty") is said with the closest plugin there is, as config keys are.
    const std::string hint = didYouMean(name, names);
    throw InputError(fmt::format("no plugin named '{}'{}: looked for {} in [{}]; found: {}.", name,
                                 hint.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", hint),
                                 libraryFileName(name), looked, found.empty() ? "none" : found));
  }
  return createFromFile(path, name);
}

std::shared_ptr<Plugin> PluginLoader::createFromFile(const std::string& path, const std::string& name) {
  std::shared_ptr<boost::dll::shared_library> lib;
  for (const auto& l : libs_)
    if (l.first == path) lib = l.second;
  if (!lib) {
    try {
      lib = std::make_shared<boost::dll::shared_library>(fs::path(path), boost::dll::load_mode::rtld_lazy |
                                                                              boost::dll::load_mode::rtld_local);
    } catch (const std::exception& e) {
      throw InputError(fmt::format("{}: cannot load plugin '{}': {}.", path, name, e.what()));
    }
    libs_.emplace_back(path, lib);
  }
  if (!lib->has("dvio_plugin_abi"))
    throw InputError(fmt::format("{}: library has no 'dvio_plugin_abi' symbol, so it is not a dvio plugin "
                                 "(export the class with DVIO_PLUGIN_EXPORT).",
                                 path));
  const int abi = lib->get_alias<PluginAbiFunction>("dvio_plugin_abi")();
  if (abi != DVIO_SDK_ABI_MAJOR)
    throw InputError(fmt::format("{}: plugin '{}' was built against dvio SDK ABI {} but this dvio has SDK ABI {}; "
                                 "rebuild the plugin against this SDK.",
                                 path, name, abi, DVIO_SDK_ABI_MAJOR));
  if (!lib->has("dvio_plugin_create"))
    throw InputError(fmt::format("{}: library has no factory symbol 'dvio_plugin_create' "
                                 "(export the class with DVIO_PLUGIN_EXPORT).",
                                 path));
  auto& factory = lib->get_alias<PluginFactory>("dvio_plugin_create");
  Plugin* raw = nullptr;
  try {
    raw = factory();
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: plugin '{}' threw while being constructed: {}.", path, name, e.what()));
  } catch (...) {
    throw InputError(fmt::format("{}: plugin '{}' threw an unknown exception while being constructed.", path, name));
  }
  if (!raw) throw InputError(fmt::format("{}: the factory of plugin '{}' returned no object.", path, name));
  // The deleter keeps the library loaded for as long as the object lives.
  return std::shared_ptr<Plugin>(raw, [lib](Plugin* p) { delete p; });
}

}  // namespace dvio
