// The run configuration (docs/config.md): the merged config tree interpreted by the strict YAML
// reader (yaml_section.hpp) into a RunConfig; plugin sections are validated later, against the
// schema each plugin declares (validateParams).
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/yaml_section.hpp"

namespace fs = std::filesystem;

namespace dvio {

// ------------------------------------------------------------------ run configuration
namespace {
/// The kernel's own numeric keys, with their ranges (docs/config.md): the same check and message
/// as a plugin parameter's.
struct KernelKey {
  const char* key;
  double lo, hi;
  const char* unit;
};
constexpr KernelKey kKernelKeys[] = {
    {"imu.gyro_noise", 1e-9, 1.0, "rad/s/sqrt(Hz)"},
    {"imu.accel_noise", 1e-9, 10.0, "m/s^2/sqrt(Hz)"},
    {"imu.gyro_walk", 1e-12, 1.0, "rad/s^2/sqrt(Hz)"},
    {"imu.accel_walk", 1e-12, 10.0, "m/s^3/sqrt(Hz)"},
    {"imu.gyro_bias", 1e-9, 1.0, "rad/s"},
    {"imu.accel_bias", 1e-7, 10.0, "m/s^2"},
    {"imu.gyro_range", 0.1, 1000.0, "rad/s"},
    {"imu.accel_range", 1.0, 10000.0, "m/s^2"},
    {"filter.chi2_percentile", 1e-6, 1.0 - 1e-9, ""},
    {"filter.chi2_multiplier", 0.01, 1000.0, ""},
    {"filter.max_velocity", 0.01, 100.0, "m/s"},
    {"filter.max_position_sigma", 0.01, 1e6, "m"},
    // A sensor rejected by the gate without a break for this long makes the kernel recover (0: never).
    {"filter.recovery_time", 0.0, 1e5, "s"},
    // Earth's gravity is 9.78 (equator) to 9.83 m/s^2 (poles); a value outside is a typo.
    {"filter.gravity", 9.7, 9.9, "m/s^2"},
    // The pose clock steps by 1/rate: above 10 kHz (beyond any IMU) it only fills the disk.
    {"output.rate", 0.001, 10000.0, "Hz"},
};

double kernelNumber(const ConfigNode& c, const std::string& key) {
  for (const auto& k : kKernelKeys)
    if (key == k.key) {
      ParamSpec spec;
      spec.min = k.lo;
      spec.max = k.hi;
      spec.unit = k.unit;
      const double v = asDouble(c, key);
      checkRange(spec, ParamValue(v), c, key);
      return v;
    }
  throw Error("kernel key '" + key + "' has no declared range");
}
}  // namespace

std::vector<ParamSpec> kernelParamSpecs() {
  std::vector<ParamSpec> out;
  for (const auto& k : kKernelKeys) {
    ParamSpec s;
    s.name = k.key;
    s.type = ParamType::Double;
    s.unit = k.unit;
    s.min = k.lo;
    s.max = k.hi;
    out.push_back(s);
  }
  return out;
}

namespace {
bool isBoolWord(const std::string& s) {
  return s == "true" || s == "True" || s == "yes" || s == "on" || s == "false" || s == "False" || s == "no" ||
         s == "off";
}

/// A string key that must be one of `choices` (the run config's enumerations).
std::string choice(const ConfigNode& n, const std::string& key, const std::vector<std::string>& choices) {
  const std::string v = asString(n, key);
  if (std::find(choices.begin(), choices.end(), v) == choices.end())
    failAt(n, fmt::format("{}: key '{}' is '{}' but must be one of: {}.", n.where(), key, v, fmt::join(choices, ", ")));
  return v;
}

void readPluginPath(const ConfigNode& n, RunConfig& rc) {
  if (n.kind == ConfigNode::Kind::Map) failAt(n, fmt::format("{}: key 'plugin_path' should be a list of folders.", n.where()));
  std::vector<const ConfigNode*> entries;
  if (n.kind == ConfigNode::Kind::Scalar) entries.push_back(&n);
  for (const ConfigNode& e : n.seq) entries.push_back(&e);
  for (const ConfigNode* e : entries) {
    fs::path p = asString(*e, "plugin_path");
    // Relative entries are relative to the file that wrote them.
    if (p.is_relative()) p = fs::path(e->file).parent_path() / p;
    rc.plugin_path.push_back(p.lexically_normal().string());
  }
}

/// The key of a section that, when written, must be a map (`~` too is refused: no silent default).
YamlSection mapSection(YamlSection& top, const std::string& k) {
  if (const ConfigNode* n = top.entry(k); n && !n->isMap())
    failAt(*n, fmt::format("{}: key '{}' should be a map.", n->where(), k));
  return top.sub(k);
}

void readImu(YamlSection s, RunConfig& rc) {
  auto given = [&](const char* k) -> const ConfigNode* {
    const ConfigNode* c = s.entry(k);
    if (c) rc.imu_given[k] = c->where();
    return c;
  };
  if (const ConfigNode* c = given("noise_from_data")) rc.imu_noise_from_data = asBool(*c, "imu.noise_from_data");
  if (const ConfigNode* c = given("gyro_range")) rc.imu_limits.gyro_range = kernelNumber(*c, "imu.gyro_range");
  if (const ConfigNode* c = given("accel_range")) rc.imu_limits.accel_range = kernelNumber(*c, "imu.accel_range");
  auto number = [&](const char* k, double& dst) {
    if (const ConfigNode* c = given(k)) dst = kernelNumber(*c, std::string("imu.") + k);
  };
  number("gyro_noise", rc.imu.gyro_noise);
  number("accel_noise", rc.imu.accel_noise);
  number("gyro_walk", rc.imu.gyro_walk);
  number("accel_walk", rc.imu.accel_walk);
  number("gyro_bias", rc.imu_gyro_bias);
  number("accel_bias", rc.imu_accel_bias);
  s.finish();
}

void readFilter(YamlSection s, FilterOptions& f) {
  if (const ConfigNode* c = s.entry("recovery_time")) f.recovery_time = kernelNumber(*c, "filter.recovery_time");
  if (const ConfigNode* c = s.entry("fej")) {
    if (c->kind != ConfigNode::Kind::Scalar || !isBoolWord(c->scalar))
      failAt(*c, fmt::format("{}: key 'filter.fej' is '{}' but must be one of: true, false.", c->where(),
                             c->kind == ConfigNode::Kind::Scalar ? c->scalar : std::string("a list or map")));
    f.fej = asBool(*c, "filter.fej");
  }
  if (const ConfigNode* c = s.entry("imu_gap")) f.stop_on_imu_gap = choice(*c, "filter.imu_gap", {"report", "stop"}) == "stop";
  if (const ConfigNode* c = s.entry("chi2_percentile")) f.chi2_percentile = kernelNumber(*c, "filter.chi2_percentile");
  if (const ConfigNode* c = s.entry("chi2_multiplier")) f.chi2_multiplier = kernelNumber(*c, "filter.chi2_multiplier");
  if (const ConfigNode* c = s.entry("max_velocity")) f.max_velocity = kernelNumber(*c, "filter.max_velocity");
  if (const ConfigNode* c = s.entry("max_position_sigma"))
    f.max_position_sigma = kernelNumber(*c, "filter.max_position_sigma");
  // Absent: meta.yaml's gravity.  Given: used, so it must be a real gravity (-1 is not ignored).
  if (const ConfigNode* c = s.entry("gravity")) f.gravity = kernelNumber(*c, "filter.gravity");
  s.finish();
}

void readInit(const ConfigNode& n, RunConfig& rc) {
  if (n.isNull()) return;
  if (!n.isMap()) failAt(n, fmt::format("{}: key 'init' should be a map with a 'type'.", n.where()));
  const ConfigNode* t = n.find("type");
  if (!t) failAt(n, fmt::format("{}: 'init' needs a 'type' naming the initializer plugin.", n.where()));
  rc.init.instance = "init";
  rc.init.type = asString(*t, "init.type");
  rc.init.section = n;
}

void readPlugins(const ConfigNode& n, RunConfig& rc) {
  if (n.isNull()) return;
  if (!n.isMap()) failAt(n, fmt::format("{}: key 'plugins' should be a map: instance name -> parameters.", n.where()));
  for (const auto& kv : n.map) {
    if (kv.second.isNull()) continue;  // `name: ~` drops the instance
    PluginInstanceConfig pc;
    pc.instance = kv.first;
    pc.type = kv.first;
    pc.section = kv.second;
    if (!kv.second.isMap())
      failAt(kv.second, fmt::format("{}: 'plugins.{}' should be a map of parameters ({{}} for defaults).",
                                    kv.second.where(), kv.first));
    if (const ConfigNode* t = kv.second.find("type")) pc.type = asString(*t, "plugins." + kv.first + ".type");
    rc.plugins.push_back(pc);
  }
}

void readOutput(YamlSection s, OutputOptions& o) {
  if (const ConfigNode* c = s.entry("trajectory")) o.trajectory = asString(*c, "output.trajectory");
  if (const ConfigNode* c = s.entry("covariance")) o.covariance = asString(*c, "output.covariance");
  if (const ConfigNode* c = s.entry("rate")) o.rate = kernelNumber(*c, "output.rate");
  s.finish();
}
}  // namespace

RunConfig interpretRunConfig(const ConfigNode& root, const std::string& file) {
  RunConfig rc;
  rc.file = file;
  rc.root = root;
  YamlSection top(&root, "", file);
  if (const ConfigNode* n = top.entry("topics")) rc.topics = *n;  // checked by the source that reads it
  if (const ConfigNode* n = top.entry("missing_streams"))
    rc.idle_without_streams = choice(*n, "missing_streams", {"not_applicable", "idle"}) == "idle";
  if (const ConfigNode* n = top.entry("dataset")) rc.dataset = asString(*n, "dataset");
  if (const ConfigNode* n = top.entry("plugin_path")) readPluginPath(*n, rc);
  readImu(mapSection(top, "imu"), rc);
  readFilter(mapSection(top, "filter"), rc.filter);
  if (const ConfigNode* n = top.entry("init")) readInit(*n, rc);
  if (const ConfigNode* n = top.entry("plugins")) readPlugins(*n, rc);
  readOutput(mapSection(top, "output"), rc.output);
  top.finish();
  return rc;
}

RunConfig loadRunConfig(const std::string& path, const std::vector<std::string>& overrides) {
  ConfigNode root = loadConfigFile(path);
  for (const auto& o : overrides) applyOverride(root, o);
  return interpretRunConfig(root, path);
}

}  // namespace dvio
