// The strict YAML section reader (yaml_section.hpp) and the located tree it reads.
#include "dvio/runtime/yaml_section.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "dvio/error.hpp"

namespace dvio {

ConfigNode configNodeFromYaml(const YAML::Node& y, const std::string& file) {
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
      for (const auto& e : y) n.seq.push_back(configNodeFromYaml(e, file));
      break;
    case YAML::NodeType::Map:
      n.kind = ConfigNode::Kind::Map;
      for (const auto& kv : y) {
        // YAML allows any node as a key ("[a, b]: 1", "? {x: 1}"); dvio's keys are names.
        if (!kv.first.IsScalar())
          throw InputError(fmt::format("{}:{}: a key must be a name, not a {} (is a ':' missing or misplaced?).", file,
                                       kv.first.Mark().line + 1, kv.first.IsSequence() ? "list" : "map"));
        const std::string key = kv.first.Scalar();
        if (n.find(key))
          throw InputError(fmt::format("{}:{}: duplicate key '{}'.", file, kv.first.Mark().line + 1, key));
        ConfigNode child = configNodeFromYaml(kv.second, file);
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

ConfigNode readYamlFile(const std::string& path, const std::string& what) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(fmt::format("{}: cannot open {}.", path, what));
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("{}:{}: not valid YAML: {}.", path, e.mark.line + 1, e.msg));
  }
  return configNodeFromYaml(root, path);
}

ConfigNode readYamlText(const std::string& text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("{}:{}: not valid YAML: {}.", origin, e.mark.line + 1, e.msg));
  }
  return configNodeFromYaml(root, origin);
}

// ------------------------------------------------------------------ YamlSection
// Scalars convert as yaml-cpp converts them (YAML::Node(text).as<T>()), the readers' rule before
// they shared this one.
namespace {
std::string shown(const ConfigNode& v) { return v.kind == ConfigNode::Kind::Scalar ? v.scalar : "not a scalar"; }
}  // namespace

YamlSection::YamlSection(const ConfigNode* node, std::string path, std::string file,
                         std::map<std::string, std::string>* given)
    : n_(node && !node->isNull() ? node : nullptr), path_(std::move(path)), file_(std::move(file)), given_(given) {
  if (n_ && !n_->isMap()) failAt(*n_, fmt::format("{}: '{}' should be a map of keys.", n_->where(), path_));
}

std::string YamlSection::where() const { return n_ ? n_->where() : file_; }

std::string YamlSection::where(const std::string& k) const {
  const ConfigNode* v = present() ? n_->find(k) : nullptr;
  return v ? v->where() : where();
}

const ConfigNode* YamlSection::raw(const std::string& k) {
  known_.insert(k);
  const ConfigNode* v = present() ? n_->find(k) : nullptr;
  if (!v || v->isNull()) return nullptr;
  if (given_) (*given_)[keyPath(k)] = v->where();
  return v;
}

const ConfigNode* YamlSection::entry(const std::string& k) {
  known_.insert(k);
  return present() ? n_->find(k) : nullptr;
}

void YamlSection::missing(const std::string& k) const {
  const std::string msg = fmt::format("{}: required key '{}' is missing.", where(), keyPath(k));
  if (n_) failAt(*n_, msg);
  throw InputError(msg);
}

void YamlSection::fail(const std::string& k, const std::string& what) const {
  const ConfigNode* v = present() ? n_->find(k) : nullptr;
  const std::string msg = fmt::format("{}: key '{}' {}.", where(k), keyPath(k), what);
  if (v) failAt(*v, msg);
  if (n_) failAt(*n_, msg);
  throw InputError(msg);
}

double YamlSection::asNum(const ConfigNode& v, const std::string& kp) const {
  if (v.kind == ConfigNode::Kind::Scalar) {
    try {
      const double x = YAML::Node(v.scalar).as<double>();
      if (std::isfinite(x)) return x;
    } catch (const YAML::Exception&) {
    }
  }
  failAt(v, fmt::format("{}: key '{}' should be a finite number but is '{}'.", v.where(), kp, shown(v)));
}

std::vector<double> YamlSection::asNums(const ConfigNode& v, const std::string& kp, int size) const {
  const bool sized = size >= 0;
  if (v.kind != ConfigNode::Kind::Seq || (sized && v.seq.size() != static_cast<size_t>(size)))
    failAt(v, sized ? fmt::format("{}: key '{}' should be a list of {} numbers.", v.where(), kp, size)
                    : fmt::format("{}: key '{}' should be a list of numbers.", v.where(), kp));
  std::vector<double> out;
  for (const ConfigNode& e : v.seq) out.push_back(asNum(e, kp));
  return out;
}

double YamlSection::num(const std::string& k, double def, bool required) {
  const ConfigNode* v = raw(k);
  if (!v) {
    if (required) missing(k);
    return def;
  }
  return asNum(*v, keyPath(k));
}

double YamlSection::positive(const std::string& k, double def, bool required) {
  const double x = num(k, def, required);
  if (!(x > 0.0)) fail(k, fmt::format("must be positive (it is {})", x));
  return x;
}

double YamlSection::nonNegative(const std::string& k, double def) {
  const double x = num(k, def);
  if (!(x >= 0.0)) fail(k, fmt::format("must not be negative (it is {})", x));
  return x;
}

void YamlSection::numbers(std::initializer_list<Number> numbers) {
  for (const Number& n : numbers) {
    switch (n.bound) {
      case Bound::Any: *n.value = num(n.key, *n.value); break;
      case Bound::Positive: *n.value = positive(n.key, *n.value); break;
      case Bound::NonNegative: *n.value = nonNegative(n.key, *n.value); break;
    }
  }
}

std::int64_t YamlSection::integer(const std::string& k, std::int64_t def) {
  const ConfigNode* v = raw(k);
  if (!v) return def;
  if (v->kind == ConfigNode::Kind::Scalar) {
    try {
      return YAML::Node(v->scalar).as<std::int64_t>();
    } catch (const YAML::Exception&) {
    }
  }
  fail(k, fmt::format("should be an integer but is '{}'", shown(*v)));
}

bool YamlSection::flag(const std::string& k, bool def) {
  const ConfigNode* v = raw(k);
  if (!v) return def;
  if (v->kind == ConfigNode::Kind::Scalar) {
    if (v->scalar == "1") return true;
    if (v->scalar == "0") return false;
    try {
      return YAML::Node(v->scalar).as<bool>();
    } catch (const YAML::Exception&) {
    }
  }
  fail(k, fmt::format("should be true or false but is '{}'", shown(*v)));
}

std::string YamlSection::str(const std::string& k, const std::string& def, const std::vector<std::string>& choices) {
  const ConfigNode* v = raw(k);
  if (!v) return def;
  if (v->kind != ConfigNode::Kind::Scalar) fail(k, "should be a string");
  if (!choices.empty() && std::find(choices.begin(), choices.end(), v->scalar) == choices.end())
    fail(k, fmt::format("should be one of {} but is '{}'", fmt::join(choices, ", "), v->scalar));
  return v->scalar;
}

std::vector<double> YamlSection::nums(const std::string& k, const std::vector<double>& def, int size, bool required) {
  const ConfigNode* v = raw(k);
  if (!v) {
    if (required) missing(k);
    return def;
  }
  return asNums(*v, keyPath(k), size);
}

YamlSection YamlSection::sub(const std::string& k, bool required) {
  const ConfigNode* v = raw(k);
  if (!v && required) missing(k);
  return YamlSection(v, keyPath(k), file_, given_);
}

void YamlSection::finish() const {
  if (!present()) return;
  const std::vector<std::string> allowed(known_.begin(), known_.end());
  checkKeys(*n_, path_.empty() ? "" : path_ + ".", allowed);
}

}  // namespace dvio
