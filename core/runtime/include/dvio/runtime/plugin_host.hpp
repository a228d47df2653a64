// The plugin host: loads the plugins a run config names, validates their parameters, knows their
// roles (clone policy, feature refiners, the initializer), drives their life cycle (configure,
// bind, finish) and is the one exception boundary between plugin code and the host.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dvio/kernel.hpp"
#include "dvio/plugin.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/plugin_loader.hpp"

namespace dvio {

/// The exception boundary.  An exception thrown inside a plugin has its vtable and destructor in
/// the plugin's library; if it escaped the host, the libraries would be unloaded while the stack
/// unwinds and the caller's handler would end in a call into unmapped code.  Called from a catch
/// block, it re-throws a copy made in the host (same type: RunError, UsageError,
/// NotApplicableError, InputError, Error, std::bad_alloc; any other std::exception as an Error,
/// its message prefixed by `context` when given).
[[noreturn]] void rethrowFromPlugin(const char* context = nullptr);

/// Runs `f` (plugin code, or host code that calls into plugins) behind the boundary.
template <class F>
decltype(auto) behindPluginBoundary(F&& f, const char* context = nullptr) {
  try {
    return std::forward<F>(f)();
  } catch (...) {
    rethrowFromPlugin(context);
  }
}

class PluginHost {
 public:
  /// Loads and validates every plugin named in `cfg` (InputError naming the config's line on any
  /// problem: an unknown plugin, a bad parameter, a role in the wrong place).
  explicit PluginHost(const RunConfig& cfg);
  PluginHost(const PluginHost&) = delete;
  PluginHost& operator=(const PluginHost&) = delete;

  const std::vector<std::shared_ptr<Plugin>>& plugins() const { return plugins_; }
  /// The initializer (nullptr when the config names none).
  Plugin* initPlugin() const { return init_plugin_.get(); }
  ClonePolicy* clonePolicy() const { return clone_policy_; }
  const std::vector<FeatureRefiner*>& featureRefiners() const { return refiners_; }

  /// The life cycle's first phase: every plugin's configure() (what it owns: variables,
  /// calibration, subscriptions).  Plugin errors reach the caller as host copies.
  void configure(Kernel& kernel);
  /// The second phase, after every configure(): each plugin's bind() resolves what it uses from
  /// the others (a missing or mistyped calibration throws here, at start).
  void bind(Kernel& kernel);
  /// Plugin::finish of every plugin.  After a failed run, one that cannot report is skipped
  /// (logged at debug level): the statistics up to a failure are what a user needs to read it.
  void finish(Kernel& kernel, bool after_failure);

 private:
  void load(const RunConfig& cfg);

  // Declaration order matters: the loader (the libraries) outlives the plugins.
  PluginLoader loader_;
  std::vector<std::shared_ptr<Plugin>> plugins_;
  std::vector<Params> params_;
  std::shared_ptr<Plugin> init_plugin_;
  Params init_params_;
  ClonePolicy* clone_policy_ = nullptr;
  std::vector<FeatureRefiner*> refiners_;
};

}  // namespace dvio
