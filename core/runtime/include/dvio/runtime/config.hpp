// Config system (PRODUCT.md §4): YAML files with `include:`, command-line `--set key.path=value`
// overrides, and validation whose every error names the file, the line and the dotted key.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dvio/dataset.hpp"
#include "dvio/params.hpp"

namespace dvio {

/// A YAML value that remembers where it came from (file and 1-based line; "--set" for overrides).
struct ConfigNode {
  enum class Kind { Null, Scalar, Map, Seq };
  Kind kind = Kind::Null;
  std::string scalar;
  std::vector<std::pair<std::string, ConfigNode>> map;  ///< insertion-ordered
  std::vector<ConfigNode> seq;
  std::string file;
  int line = 0;
  /// Given on the command line (--set): an error found in it is a usage error (exit 2), not
  /// rejected input (exit 1).  See failAt.
  bool command_line = false;

  bool isMap() const { return kind == Kind::Map; }
  bool isNull() const { return kind == Kind::Null; }
  const ConfigNode* find(const std::string& key) const;
  ConfigNode* find(const std::string& key);
  void set(const std::string& key, ConfigNode value);
  bool erase(const std::string& key);
  /// "file:line" for messages.
  std::string where() const;
};

/// Throws the error for a bad value at `n`, `message` naming it: a UsageError when the value was
/// given on the command line (n.command_line), else an InputError.  The exit status follows the
/// type (apps/dvio/main.cpp, docs/reliability.md).
[[noreturn]] void failAt(const ConfigNode& n, const std::string& message);

/// Loads `path`, resolving `include:` (relative to the including file; cycles are errors) and
/// merging: the including file's keys override the included ones, maps merge recursively.
ConfigNode loadConfigFile(const std::string& path);

/// Parses a YAML text (for tests and --set values).
ConfigNode parseConfigText(const std::string& text, const std::string& origin);

/// Applies one `key.path=value` override (value is YAML: numbers, [lists], ~ removes the key).
/// List elements are addressed by index: `plugins.dvl_velocity.sigma.0=0.1`.
void applyOverride(ConfigNode& root, const std::string& assignment);

/// Typed access with file/line errors.
double asDouble(const ConfigNode& n, const std::string& key);
std::int64_t asInt(const ConfigNode& n, const std::string& key);
bool asBool(const ConfigNode& n, const std::string& key);
std::string asString(const ConfigNode& n, const std::string& key);
std::vector<double> asDoubleList(const ConfigNode& n, const std::string& key);
std::vector<std::string> asStringList(const ConfigNode& n, const std::string& key);

/// Closest of `candidates` to `word` by edit distance, or "" when none is close.
std::string didYouMean(const std::string& word, const std::vector<std::string>& candidates);

/// Rejects keys of `map` not in `allowed` ("file:line: unknown key 'a.b' (did you mean 'c'?)").
void checkKeys(const ConfigNode& map, const std::string& prefix, const std::vector<std::string>& allowed);

/// Validates one plugin section against its declarations (the `type` key is skipped).
/// "[lo, hi] unit" of a ranged parameter ("" when it has no range), as `dvio plugins --describe` prints it.
std::string rangeText(const ParamSpec& spec);
/// Throws the file:line error for a number (or list element) outside its declared range.
void checkRange(const ParamSpec& spec, const ParamValue& v, const ConfigNode& n, const std::string& key);

/// The kernel's own numeric keys (imu.*, filter.*, output.rate) with their ranges.
std::vector<ParamSpec> kernelParamSpecs();

Params validateParams(const ParamSchema& schema, const ConfigNode* section, const std::string& prefix,
                      const std::string& instance, const ConfigNode& owner);

// ------------------------------------------------------------------ the run configuration
struct PluginInstanceConfig {
  std::string instance;  ///< key in `plugins:`
  std::string type;      ///< plugin name (= instance unless `type:` says otherwise)
  ConfigNode section;    ///< its parameters
};

struct FilterOptions {
  double chi2_percentile = 0.95;
  double chi2_multiplier = 1.0;
  double max_velocity = 5.0;          ///< m/s: beyond this the run is declared diverged
  double max_position_sigma = 500.0;  ///< m
  double gravity = -1.0;              ///< m/s^2; negative: from the dataset's meta.yaml
  bool stop_on_imu_gap = false;       ///< filter.imu_gap: stop (default: report and propagate across)
  /// filter.fej (default true): first-estimate Jacobians (variable.hpp, observability.hpp): Φ at
  /// the first estimates of the IMU pose and velocity, every update's Jacobians at the first
  /// estimates or constrained to the unobservable directions there, so that the unobservable
  /// global yaw and position stay unobservable in the linearized filter.  false: every Jacobian at
  /// the current estimate.
  bool fej = true;
  /// filter.recovery_time (s; 0: never): a sensor whose every update the gate rejected for this
  /// long, with no acceptance between, tells the kernel that the state, not the sensor, is wrong;
  /// the kernel inflates the covariance of what the sensor observes so that its update passes
  /// (FilterCore::update, docs/reliability.md "Gate recovery").
  double recovery_time = 10.0;
};

/// The IMU's measuring range (docs/reliability.md): a sample beyond it is implausible and rejected.
/// Defaults: a typical MEMS/FOG unit's full scale, 2000 deg/s and 16 g per axis.
struct ImuLimits {
  double gyro_range = 34.9;     ///< rad/s per axis
  double accel_range = 156.9;   ///< m/s^2 per axis
};

struct OutputOptions {
  std::string trajectory;  ///< TUM file ("" none)
  std::string covariance;  ///< per-pose covariance CSV ("" none)
  double rate = 10.0;      ///< Hz, pose rate when no plugin consumes camera frames
};

struct RunConfig {
  std::string file;  ///< top-level config path
  std::string dataset = "synthetic:icewater?seed=1";
  std::vector<std::string> plugin_path;  ///< absolute
  ImuNoise imu;
  ImuLimits imu_limits;
  std::map<std::string, std::string> imu_given;  ///< imu keys the config set -> where (others from meta.yaml)
  double imu_gyro_bias = 0.0, imu_accel_bias = 0.0;  ///< imu.gyro_bias / imu.accel_bias (0: not set)
  /// imu.noise_from_data (default true): when the IMU's scatter at the start is several times what
  /// the noise densities imply, the measured figure is used (Estimator::adoptMeasuredImuNoise).
  bool imu_noise_from_data = true;
  PluginInstanceConfig init;  ///< the initializer (type empty: none)
  FilterOptions filter;
  std::vector<PluginInstanceConfig> plugins;
  OutputOptions output;
  /// `topics:` (docs/config.md): which topic of a recording feeds which stream; read by the source
  /// kinds that need it (ROS bags), Null when absent.
  ConfigNode topics;
  ConfigNode root;  ///< merged tree, for printing
  /// `missing_streams` (docs/config.md): a sensor plugin none of whose streams the recording has
  /// makes the case not applicable (default, NotApplicableError, exit 3); `idle` runs it anyway,
  /// the plugin receiving nothing.
  bool idle_without_streams = false;
  /// Parameters given on the command line for every plugin that declares them (e.g.
  /// `--save-tracks DIR` -> save_tracks_dir); a plugin's own section wins.
  std::map<std::string, std::string> broadcast_params;
};

/// Interprets the merged tree (unknown top-level keys and wrong types are InputErrors).
RunConfig interpretRunConfig(const ConfigNode& root, const std::string& file);

/// Loads, applies overrides, interprets.
RunConfig loadRunConfig(const std::string& path, const std::vector<std::string>& overrides);

/// Renders a tree back as YAML (for `dvio run --print-config` and sweep configs).
std::string toYaml(const ConfigNode& n);

}  // namespace dvio
