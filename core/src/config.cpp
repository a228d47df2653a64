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
#include "dvio/runtime/yaml_section.hpp"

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
  ConfigNode node = configNodeFromYaml(parseYamlFile(canon.string()), canon.string());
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
    return configNodeFromYaml(YAML::Load(text), origin);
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
