#include "dvio/runtime/config.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <set>

#include "dvio/error.hpp"

namespace fs = std::filesystem;

namespace dvio {

// ------------------------------------------------------------------ ConfigNode
const ConfigNode* ConfigNode::find(const std::string& key) const {
  for (const auto& kv : map)
    if (kv.first == key) return &kv.second;
  return nullptr;
}
ConfigNode* ConfigNode::find(const std::string& key) {
  for (auto& kv : map)
    if (kv.first == key) return &kv.second;
  return nullptr;
}
void ConfigNode::set(const std::string& key, ConfigNode value) {
  if (ConfigNode* n = find(key)) {
    *n = std::move(value);
    return;
  }
  map.emplace_back(key, std::move(value));
}
bool ConfigNode::erase(const std::string& key) {
  for (auto it = map.begin(); it != map.end(); ++it)
    if (it->first == key) {
      map.erase(it);
      return true;
    }
  return false;
}
void failAt(const ConfigNode& n, const std::string& message) {
  if (n.command_line) throw UsageError(message);
  throw InputError(message);
}

std::string ConfigNode::where() const {
  if (line > 0) return fmt::format("{}:{}", file, line);
  return file;
}

// ------------------------------------------------------------------ loading
namespace {

ConfigNode fromYaml(const YAML::Node& y, const std::string& file) {
  ConfigNode n;
  n.file = file;
  n.line = y.Mark().line >= 0 ? y.Mark().line + 1 : 0;
  switch (y.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined: n.kind = ConfigNode::Kind::Null; break;
    case YAML::NodeType::Scalar:
      n.kind = ConfigNode::Kind::Scalar;
      n.scalar = y.Scalar();
      break;
    case YAML::NodeType::Sequence:
      n.kind = ConfigNode::Kind::Seq;
      for (const auto& e : y) n.seq.push_back(fromYaml(e, file));
      break;
    case YAML::NodeType::Map:
      n.kind = ConfigNode::Kind::Map;
      for (const auto& kv : y) {
        // YAML allows any node as a key ("[a, b]: 1", "? {x: 1}"); a config's keys are names.
        if (!kv.first.IsScalar())
          throw InputError(fmt::format("{}:{}: a key must be a name, not a {} (is a ':' missing or misplaced?).", file,
                                       kv.first.Mark().line + 1, kv.first.IsSequence() ? "list" : "map"));
        const std::string key = kv.first.Scalar();
        if (n.find(key))
          throw InputError(fmt::format("{}:{}: duplicate key '{}'.", file, kv.first.Mark().line + 1, key));
        ConfigNode child = fromYaml(kv.second, file);
        // A map or list is located at its key (a block one starts on the next line): that is where
        // a reader looks for a section, e.g. for the parameters it leaves at their defaults.
        if (child.line == 0 || child.kind == ConfigNode::Kind::Map || child.kind == ConfigNode::Kind::Seq)
          child.line = kv.first.Mark().line + 1;
        n.map.emplace_back(key, std::move(child));
      }
      break;
  }
  return n;
}

YAML::Node parseYamlFile(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path + ": cannot open the config file.");
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("{}:{}: YAML syntax error: {}.", path, e.mark.line + 1, e.msg));
  }
}

/// Recursive merge: `over` wins; maps merge key by key.
void merge(ConfigNode& base, const ConfigNode& over) {
  if (base.isMap() && over.isMap()) {
    for (const auto& kv : over.map) {
      ConfigNode* b = base.find(kv.first);
      if (b && b->isMap() && kv.second.isMap())
        merge(*b, kv.second);
      else
        base.set(kv.first, kv.second);
    }
    return;
  }
  base = over;
}

ConfigNode loadRecursive(const std::string& path, std::vector<std::string>& stack, const std::string& from) {
  std::error_code ec;
  fs::path canon = fs::weakly_canonical(fs::absolute(path), ec);
  const std::string key = canon.string();
  if (std::find(stack.begin(), stack.end(), key) != stack.end()) {
    std::string chain;
    for (const auto& s : stack) chain += fs::path(s).filename().string() + " -> ";
    chain += canon.filename().string();
    throw InputError(fmt::format("{}: include cycle ({}).", from.empty() ? path : from, chain));
  }
  if (!fs::exists(canon)) {
    if (from.empty()) throw InputError(path + ": config file not found.");
    throw InputError(fmt::format("{}: included file '{}' not found.", from, path));
  }
  // A device or FIFO (/dev/zero, /dev/stdin) would be read without end.
  if (!fs::is_regular_file(canon)) {
    if (from.empty()) throw InputError(path + ": the config is not a regular file.");
    throw InputError(fmt::format("{}: included file '{}' is not a regular file.", from, path));
  }
  ConfigNode node = fromYaml(parseYamlFile(canon.string()), canon.string());
  if (node.isNull()) {
    node.kind = ConfigNode::Kind::Map;
  }
  if (!node.isMap()) throw InputError(fmt::format("{}:{}: a config file must be a YAML map.", canon.string(), node.line));
  const ConfigNode* inc = node.find("include");
  if (!inc) return node;
  std::vector<const ConfigNode*> files;
  if (inc->kind == ConfigNode::Kind::Scalar)
    files.push_back(inc);
  else if (inc->kind == ConfigNode::Kind::Seq)
    for (const auto& e : inc->seq) files.push_back(&e);
  else
    failAt(*inc, fmt::format("{}: key 'include' must be a file name or a list of file names.", inc->where()));
  stack.push_back(key);
  ConfigNode base;
  base.kind = ConfigNode::Kind::Map;
  base.file = canon.string();
  for (const ConfigNode* f : files) {
    if (f->kind != ConfigNode::Kind::Scalar)
      failAt(*f, fmt::format("{}: 'include' entries must be file names.", f->where()));
    fs::path p = f->scalar;
    if (p.is_relative()) p = canon.parent_path() / p;
    merge(base, loadRecursive(p.string(), stack, f->where()));
  }
  stack.pop_back();
  ConfigNode self = node;
  self.erase("include");
  merge(base, self);
  base.file = canon.string();
  base.line = node.line;
  return base;
}

}  // namespace

ConfigNode loadConfigFile(const std::string& path) {
  std::vector<std::string> stack;
  return loadRecursive(path, stack, "");
}

ConfigNode parseConfigText(const std::string& text, const std::string& origin) {
  try {
    return fromYaml(YAML::Load(text), origin);
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("{}: YAML syntax error: {}.", origin, e.msg));
  }
}

namespace {
bool isIndex(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}
}  // namespace

void applyOverride(ConfigNode& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw UsageError(fmt::format("--set '{}': expected key.path=value.", assignment));
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  const std::string origin = "--set " + path;
  ConfigNode value;
  try {
    value = parseConfigText(text.empty() ? "~" : text, origin);
  } catch (const InputError& e) {
    throw UsageError(e.what());  // the value's YAML is the command line's
  }
  // Located by the override alone ("--set a.b: ..."): the line within its one-line text says nothing.
  // Marked as the command line's: whatever is later found wrong with it is a usage error (failAt).
  std::function<void(ConfigNode&)> locate = [&](ConfigNode& n) {
    n.file = origin;
    n.line = 0;
    n.command_line = true;
    for (auto& kv : n.map) locate(kv.second);
    for (auto& e : n.seq) locate(e);
  };
  locate(value);
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t dot = path.find('.', start);
    parts.push_back(path.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  for (const auto& p : parts)
    if (p.empty()) throw UsageError(fmt::format("--set '{}': empty key in the path.", assignment));
  ConfigNode* cur = &root;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    const std::string& k = parts[i];
    if (cur->kind == ConfigNode::Kind::Seq && isIndex(k)) {
      const size_t idx = std::stoul(k);
      if (idx >= cur->seq.size())
        throw UsageError(fmt::format("--set {}: index {} is past the end of the list ({} elements).", path, idx,
                                     cur->seq.size()));
      cur = &cur->seq[idx];
      continue;
    }
    if (cur->isNull()) {
      cur->kind = ConfigNode::Kind::Map;
      cur->file = origin;
    }
    if (!cur->isMap())
      throw UsageError(fmt::format("--set {}: '{}' is not a map.", path, k));
    ConfigNode* next = cur->find(k);
    if (!next) {
      ConfigNode m;
      m.kind = ConfigNode::Kind::Map;
      m.file = origin;
      cur->set(k, m);
      next = cur->find(k);
    }
    cur = next;
  }
  const std::string& last = parts.back();
  if (cur->kind == ConfigNode::Kind::Seq && isIndex(last)) {
    const size_t idx = std::stoul(last);
    if (idx >= cur->seq.size())
      throw UsageError(fmt::format("--set {}: index {} is past the end of the list ({} elements).", path, idx,
                                   cur->seq.size()));
    cur->seq[idx] = value;
    return;
  }
  if (cur->isNull()) cur->kind = ConfigNode::Kind::Map;
  if (!cur->isMap()) throw UsageError(fmt::format("--set {}: the parent of '{}' is not a map.", path, last));
  if (value.isNull())
    cur->erase(last);  // `~` removes the key (e.g. --set plugins.keyframe=~ drops a plugin)
  else
    cur->set(last, value);
}

// ------------------------------------------------------------------ typed access
namespace {
[[noreturn]] void typeError(const ConfigNode& n, const std::string& key, const char* want) {
  std::string got = n.kind == ConfigNode::Kind::Scalar ? "'" + n.scalar + "'"
                    : n.kind == ConfigNode::Kind::Map  ? "a map"
                    : n.kind == ConfigNode::Kind::Seq  ? "a list"
                                                       : "empty";
  failAt(n, fmt::format("{}: key '{}' should be {} but is {}.", n.where(), key, want, got));
}
bool parseDouble(const std::string& s, double& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(s.c_str(), &end);
  if (*end != '\0' || errno == ERANGE) {
    if (s == ".inf" || s == "inf") {
      v = HUGE_VAL;
      return true;
    }
    return false;
  }
  return true;
}
}  // namespace

double asDouble(const ConfigNode& n, const std::string& key) {
  double v = 0;
  if (n.kind != ConfigNode::Kind::Scalar || !parseDouble(n.scalar, v)) typeError(n, key, "a number");
  return v;
}
std::int64_t asInt(const ConfigNode& n, const std::string& key) {
  if (n.kind != ConfigNode::Kind::Scalar) typeError(n, key, "an integer");
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(n.scalar.c_str(), &end, 10);
  if (n.scalar.empty() || *end != '\0' || errno == ERANGE) typeError(n, key, "an integer");
  return v;
}
bool asBool(const ConfigNode& n, const std::string& key) {
  if (n.kind == ConfigNode::Kind::Scalar) {
    const std::string& s = n.scalar;
    if (s == "true" || s == "True" || s == "yes" || s == "on") return true;
    if (s == "false" || s == "False" || s == "no" || s == "off") return false;
  }
  typeError(n, key, "true or false");
}
std::string asString(const ConfigNode& n, const std::string& key) {
  if (n.kind != ConfigNode::Kind::Scalar) typeError(n, key, "a string");
  return n.scalar;
}
std::vector<double> asDoubleList(const ConfigNode& n, const std::string& key) {
  if (n.kind != ConfigNode::Kind::Seq) typeError(n, key, "a list of numbers");
  std::vector<double> v;
  for (size_t i = 0; i < n.seq.size(); ++i) v.push_back(asDouble(n.seq[i], fmt::format("{}[{}]", key, i)));
  return v;
}
std::vector<std::string> asStringList(const ConfigNode& n, const std::string& key) {
  if (n.kind == ConfigNode::Kind::Null) return {};
  if (n.kind != ConfigNode::Kind::Seq) typeError(n, key, "a list of strings");
  std::vector<std::string> v;
  for (size_t i = 0; i < n.seq.size(); ++i) v.push_back(asString(n.seq[i], fmt::format("{}[{}]", key, i)));
  return v;
}

std::string didYouMean(const std::string& word, const std::vector<std::string>& candidates) {
  auto dist = [](const std::string& a, const std::string& b) {
    std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
      cur[0] = i;
      for (size_t j = 1; j <= b.size(); ++j)
        cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      std::swap(prev, cur);
    }
    return prev[b.size()];
  };
  std::string best;
  size_t bestd = std::max<size_t>(2, word.size() / 3) + 1;
  for (const auto& c : candidates) {
    const size_t d = dist(word, c);
    if (d < bestd) {
      bestd = d;
      best = c;
    }
  }
  return best;
}

void checkKeys(const ConfigNode& map, const std::string& prefix, const std::vector<std::string>& allowed) {
  for (const auto& kv : map.map) {
    if (std::find(allowed.begin(), allowed.end(), kv.first) != allowed.end()) continue;
    const std::string hint = didYouMean(kv.first, allowed);
    failAt(kv.second, fmt::format("{}: unknown key '{}{}'{}.", kv.second.where(), prefix, kv.first,
                                 hint.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", hint)));
  }
}

std::string rangeText(const ParamSpec& spec) {
  if (!spec.min && !spec.max) return {};
  auto num = [](double v) { return Params::show(v); };
  return fmt::format("[{}, {}]{}", spec.min ? num(*spec.min) : "-inf", spec.max ? num(*spec.max) : "inf",
                     spec.unit.empty() ? "" : " " + spec.unit);
}

void checkRange(const ParamSpec& spec, const ParamValue& v, const ConfigNode& n, const std::string& key) {
  if (!spec.min && !spec.max) return;
  auto inside = [&](double x) { return (!spec.min || x >= *spec.min) && (!spec.max || x <= *spec.max); };
  auto bad = [&](const std::string& what, double x) {
    failAt(n, fmt::format("{}: key '{}'{} is {} but must lie in {}.", n.where(), key, what, Params::show(x),
                          rangeText(spec)));
  };
  if (const auto* d = std::get_if<double>(&v)) {
    if (!inside(*d)) bad("", *d);
  } else if (const auto* i = std::get_if<std::int64_t>(&v)) {
    if (!inside(static_cast<double>(*i))) bad("", static_cast<double>(*i));
  } else if (const auto* l = std::get_if<std::vector<double>>(&v)) {
    for (size_t k = 0; k < l->size(); ++k)
      if (!inside((*l)[k])) bad(fmt::format(" element {}", k), (*l)[k]);
  }
}

Params validateParams(const ParamSchema& schema, const ConfigNode* section, const std::string& prefix,
                      const std::string& instance, const ConfigNode& owner) {
  Params out(instance, prefix);
  out.setSectionWhere((section && !section->isNull() ? *section : owner).where());
  std::vector<std::string> allowed{"type"};
  for (const auto& s : schema.specs()) allowed.push_back(s.name);
  if (section && !section->isNull()) {
    if (!section->isMap())
      failAt(*section, fmt::format("{}: '{}' should be a map of parameters.", section->where(), prefix));
    checkKeys(*section, prefix + ".", allowed);
  }
  for (const auto& spec : schema.specs()) {
    const ConfigNode* n = section ? section->find(spec.name) : nullptr;
    const std::string key = prefix + "." + spec.name;
    if (!n) {
      if (!spec.default_value)
        failAt((section ? *section : owner), fmt::format("{}: '{}' requires key '{}' ({}).", (section ? *section : owner).where(), prefix,
                                     spec.name, spec.doc));
      out.set(spec.name, *spec.default_value, false);
      continue;
    }
    ParamValue v;
    switch (spec.type) {
      case ParamType::Bool: v = asBool(*n, key); break;
      case ParamType::Int: v = asInt(*n, key); break;
      case ParamType::Double: v = asDouble(*n, key); break;
      case ParamType::String: {
        std::string s = asString(*n, key);
        if (!spec.choices.empty() && std::find(spec.choices.begin(), spec.choices.end(), s) == spec.choices.end()) {
          std::string list;
          for (const auto& c : spec.choices) list += (list.empty() ? "" : ", ") + c;
          failAt(*n, fmt::format("{}: key '{}' is '{}' but must be one of: {}.", n->where(), key, s, list));
        }
        v = s;
        break;
      }
      case ParamType::DoubleList: {
        auto l = asDoubleList(*n, key);
        if (spec.list_size >= 0 && static_cast<int>(l.size()) != spec.list_size)
          failAt(*n, fmt::format("{}: key '{}' needs {} numbers but has {}.", n->where(), key, spec.list_size,
                                       l.size()));
        v = l;
        break;
      }
      case ParamType::StringList: v = asStringList(*n, key); break;
    }
    checkRange(spec, v, *n, key);
    out.set(spec.name, v, true, n->where(), n->command_line);
  }
  return out;
}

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

RunConfig interpretRunConfig(const ConfigNode& root, const std::string& file) {
  RunConfig rc;
  rc.file = file;
  rc.root = root;
  checkKeys(root, "",
            {"dataset", "plugin_path", "imu", "init", "filter", "plugins", "output", "topics", "missing_streams"});
  if (const ConfigNode* n = root.find("topics")) rc.topics = *n;  // checked by the source that reads it
  if (const ConfigNode* n = root.find("missing_streams")) {
    const std::string v = asString(*n, "missing_streams");
    if (v != "not_applicable" && v != "idle")
      failAt(*n, fmt::format("{}: key 'missing_streams' is '{}' but must be one of: not_applicable, idle.", n->where(), v));
    rc.idle_without_streams = v == "idle";
  }
  const fs::path dir = fs::absolute(file).parent_path();

  if (const ConfigNode* n = root.find("dataset")) rc.dataset = asString(*n, "dataset");
  if (const ConfigNode* n = root.find("plugin_path")) {
    for (size_t i = 0; i < n->seq.size() || (n->kind == ConfigNode::Kind::Scalar && i == 0); ++i) {
      const ConfigNode& e = n->kind == ConfigNode::Kind::Scalar ? *n : n->seq[i];
      fs::path p = asString(e, "plugin_path");
      // Relative entries are relative to the file that wrote them.
      if (p.is_relative()) p = fs::path(e.file).parent_path() / p;
      rc.plugin_path.push_back(p.lexically_normal().string());
      if (n->kind == ConfigNode::Kind::Scalar) break;
    }
    if (n->kind == ConfigNode::Kind::Map) failAt(*n, fmt::format("{}: key 'plugin_path' should be a list of folders.", n->where()));
  }
  if (const ConfigNode* n = root.find("imu")) {
    if (!n->isMap()) failAt(*n, fmt::format("{}: key 'imu' should be a map.", n->where()));
    checkKeys(*n, "imu.", {"gyro_noise", "accel_noise", "gyro_walk", "accel_walk", "gyro_bias", "accel_bias",
                           "gyro_range", "accel_range", "noise_from_data"});
    if (const ConfigNode* c = n->find("noise_from_data")) {
      rc.imu_noise_from_data = asBool(*c, "imu.noise_from_data");
      rc.imu_given["noise_from_data"] = c->where();
    }
    if (const ConfigNode* c = n->find("gyro_range")) {
      rc.imu_limits.gyro_range = kernelNumber(*c, "imu.gyro_range");
      rc.imu_given["gyro_range"] = c->where();
    }
    if (const ConfigNode* c = n->find("accel_range")) {
      rc.imu_limits.accel_range = kernelNumber(*c, "imu.accel_range");
      rc.imu_given["accel_range"] = c->where();
    }
    auto get = [&](const char* k, double& dst) {
      if (const ConfigNode* c = n->find(k)) {
        dst = kernelNumber(*c, std::string("imu.") + k);
        rc.imu_given[k] = c->where();
      }
    };
    get("gyro_noise", rc.imu.gyro_noise);
    get("accel_noise", rc.imu.accel_noise);
    get("gyro_walk", rc.imu.gyro_walk);
    get("accel_walk", rc.imu.accel_walk);
    get("gyro_bias", rc.imu_gyro_bias);
    get("accel_bias", rc.imu_accel_bias);
  }
  if (const ConfigNode* n = root.find("filter")) {
    if (!n->isMap()) failAt(*n, fmt::format("{}: key 'filter' should be a map.", n->where()));
    checkKeys(*n, "filter.",
              {"chi2_percentile", "chi2_multiplier", "max_velocity", "max_position_sigma", "gravity", "imu_gap", "fej",
               "recovery_time"});
    if (const ConfigNode* c = n->find("recovery_time")) rc.filter.recovery_time = kernelNumber(*c, "filter.recovery_time");
    if (const ConfigNode* c = n->find("fej")) {
      if (c->kind != ConfigNode::Kind::Scalar ||
          !(c->scalar == "true" || c->scalar == "True" || c->scalar == "yes" || c->scalar == "on" ||
            c->scalar == "false" || c->scalar == "False" || c->scalar == "no" || c->scalar == "off"))
        failAt(*c, fmt::format("{}: key 'filter.fej' is '{}' but must be one of: true, false.", c->where(),
                                     c->kind == ConfigNode::Kind::Scalar ? c->scalar : std::string("a list or map")));
      rc.filter.fej = asBool(*c, "filter.fej");
    }
    if (const ConfigNode* c = n->find("imu_gap")) {
      const std::string v = asString(*c, "filter.imu_gap");
      if (v != "report" && v != "stop")
        failAt(*c, fmt::format("{}: key 'filter.imu_gap' is '{}' but must be one of: report, stop.", c->where(), v));
      rc.filter.stop_on_imu_gap = v == "stop";
    }
    if (const ConfigNode* c = n->find("chi2_percentile"))
      rc.filter.chi2_percentile = kernelNumber(*c, "filter.chi2_percentile");
    if (const ConfigNode* c = n->find("chi2_multiplier"))
      rc.filter.chi2_multiplier = kernelNumber(*c, "filter.chi2_multiplier");
    if (const ConfigNode* c = n->find("max_velocity")) rc.filter.max_velocity = kernelNumber(*c, "filter.max_velocity");
    if (const ConfigNode* c = n->find("max_position_sigma"))
      rc.filter.max_position_sigma = kernelNumber(*c, "filter.max_position_sigma");
    // Absent: meta.yaml's gravity.  Given: used, so it must be a real gravity (-1 is not ignored).
    if (const ConfigNode* c = n->find("gravity")) rc.filter.gravity = kernelNumber(*c, "filter.gravity");
  }
  if (const ConfigNode* n = root.find("init")) {
    if (!n->isNull()) {
      if (!n->isMap()) failAt(*n, fmt::format("{}: key 'init' should be a map with a 'type'.", n->where()));
      const ConfigNode* t = n->find("type");
      if (!t) failAt(*n, fmt::format("{}: 'init' needs a 'type' naming the initializer plugin.", n->where()));
      rc.init.instance = "init";
      rc.init.type = asString(*t, "init.type");
      rc.init.section = *n;
    }
  }
  if (const ConfigNode* n = root.find("plugins")) {
    if (!n->isNull()) {
      if (!n->isMap()) failAt(*n, fmt::format("{}: key 'plugins' should be a map: instance name -> parameters.", n->where()));
      for (const auto& kv : n->map) {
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
  }
  if (const ConfigNode* n = root.find("output")) {
    if (!n->isMap()) failAt(*n, fmt::format("{}: key 'output' should be a map.", n->where()));
    checkKeys(*n, "output.", {"trajectory", "covariance", "rate"});
    auto path = [&](const ConfigNode& c, const std::string& key) {
      fs::path p = asString(c, key);
      return p.string();
    };
    if (const ConfigNode* c = n->find("trajectory")) rc.output.trajectory = path(*c, "output.trajectory");
    if (const ConfigNode* c = n->find("covariance")) rc.output.covariance = path(*c, "output.covariance");
    if (const ConfigNode* c = n->find("rate")) {
      rc.output.rate = kernelNumber(*c, "output.rate");
    }
  }
  (void)dir;
  return rc;
}

RunConfig loadRunConfig(const std::string& path, const std::vector<std::string>& overrides) {
  ConfigNode root = loadConfigFile(path);
  for (const auto& o : overrides) applyOverride(root, o);
  return interpretRunConfig(root, path);
}

namespace {
void emit(YAML::Emitter& e, const ConfigNode& n) {
  switch (n.kind) {
    case ConfigNode::Kind::Null: e << YAML::Null; break;
    case ConfigNode::Kind::Scalar: e << n.scalar; break;
    case ConfigNode::Kind::Seq:
      e << YAML::Flow << YAML::BeginSeq;
      for (const auto& c : n.seq) emit(e, c);
      e << YAML::EndSeq;
      break;
    case ConfigNode::Kind::Map:
      e << YAML::BeginMap;
      for (const auto& kv : n.map) {
        e << YAML::Key << kv.first << YAML::Value;
        emit(e, kv.second);
      }
      e << YAML::EndMap;
      break;
  }
}
}  // namespace

std::string toYaml(const ConfigNode& n) {
  YAML::Emitter e;
  emit(e, n);
  return std::string(e.c_str()) + "\n";
}

}  // namespace dvio
