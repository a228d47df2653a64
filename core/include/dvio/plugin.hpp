// Plugin interface and export macro.  A plugin is one class in one shared library:
//
//   class MySensor : public dvio::Plugin { ... };
//   DVIO_PLUGIN_EXPORT(MySensor)
//
// Life cycle (SDK ABI 5): constructed by the factory -> declare() -> configure() with validated
// parameters (declares and registers what the plugin owns) -> bind() once every plugin is
// configured (resolves what it uses from others: Kernel::bindCalibration) -> onMeasurement() for
// each subscribed measurement -> finish() -> destroyed (before its library is unloaded).  See
// docs/plugin-guide.md.
#pragma once

#include <boost/dll/alias.hpp>
#include <string>
#include <vector>

#include "dvio/kernel.hpp"
#include "dvio/params.hpp"
#include "dvio/roles.hpp"
#include "dvio/version.hpp"
#include "dvio/visibility.hpp"

namespace dvio {

enum class Role { SensorUpdate, ClonePolicy, FeatureRefiner, Initializer };

/// The role's name, as `dvio plugins` and configs say it (in the enumerators' order).
inline const char* toString(Role r) {
  static const char* const names[] = {"sensor-update", "clone-policy", "feature-refiner", "initializer"};
  return enumName(r, names);
}

struct PluginInfo {
  std::string name;         ///< the name a config uses (`type:` or the instance key)
  std::string version;      ///< plugin's own version
  std::string description;  ///< one line
  std::vector<Role> roles;
};

class DVIO_VISIBLE Plugin {
 public:
  virtual ~Plugin() = default;

  virtual PluginInfo info() const = 0;
  /// Declares the parameters of an instance.
  virtual void declare(ParamSchema& schema) const = 0;
  /// Reads parameters, subscribes to streams, registers what the plugin owns: its variables and
  /// calibration (Kernel::registerVariable, registerCalibration) and its readers.
  virtual void configure(const Params& params, Kernel& kernel) = 0;
  /// Called once after every plugin is configured and before the first measurement: resolves what
  /// the plugin uses from other plugins as typed references (Kernel::bindCalibration,
  /// requireCalibration).  A missing or mistyped calibration throws here, at start.
  virtual void bind(Kernel& kernel) { (void)kernel; }

  /// A subscribed measurement, with the state propagated to processingTime(m).
  virtual void onMeasurement(const Measurement& m, Kernel& kernel) {
    (void)m;
    (void)kernel;
  }
  /// IMU-clock time at which `m` is to be processed (e.g. m.t + estimated time offset).
  virtual double processingTime(const Measurement& m) const { return m.t; }
  /// End of the run: report statistics (Kernel::report).  Also called after a failed run, so that
  /// the statistics up to the failure reach the summary: do not update the state here.
  virtual void finish(Kernel& kernel) { (void)kernel; }

  virtual ClonePolicy* asClonePolicy() { return nullptr; }
  virtual FeatureRefiner* asFeatureRefiner() { return nullptr; }
  virtual Initializer* asInitializer() { return nullptr; }

  /// Instance name from the config (set by the host before configure()).
  const std::string& instanceName() const { return instance_; }
  void setInstanceName(const std::string& n) { instance_ = n; }

 private:
  std::string instance_;
};

using PluginFactory = Plugin*();
using PluginAbiFunction = int();

}  // namespace dvio

/// Exports `Class` as a dvio plugin: a factory and the SDK ABI stamp it was built against.
#define DVIO_PLUGIN_EXPORT(Class)                                             \
  namespace dvio_plugin_export {                                              \
  inline ::dvio::Plugin* create() { return new Class(); }                     \
  inline int abi() { return DVIO_SDK_ABI_MAJOR; }                             \
  }                                                                           \
  BOOST_DLL_ALIAS(dvio_plugin_export::create, dvio_plugin_create)             \
  BOOST_DLL_ALIAS(dvio_plugin_export::abi, dvio_plugin_abi)
