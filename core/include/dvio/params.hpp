// Parameter declarations.  Each plugin declares its parameters (name, type, default, unit, one-line
// doc); the host validates the plugin's YAML section against them (unknown keys, wrong types,
// missing required keys are errors with file and line) and hands the plugin typed values.  The
// same declarations print with `dvio plugins --describe NAME`.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "dvio/error.hpp"

namespace dvio {

enum class ParamType { Bool, Int, Double, String, DoubleList, StringList };

inline const char* toString(ParamType t) {
  switch (t) {
    case ParamType::Bool: return "bool";
    case ParamType::Int: return "int";
    case ParamType::Double: return "double";
    case ParamType::String: return "string";
    case ParamType::DoubleList: return "list<double>";
    case ParamType::StringList: return "list<string>";
  }
  return "?";
}

using ParamValue = std::variant<bool, std::int64_t, double, std::string, std::vector<double>, std::vector<std::string>>;

struct ParamSpec {
  std::string name;
  ParamType type = ParamType::Double;
  std::optional<ParamValue> default_value;  ///< none: the key is required
  std::string unit;                         ///< "" when dimensionless
  std::string doc;                          ///< one line
  int list_size = -1;                       ///< for lists: required length, -1 any
  std::vector<std::string> choices;         ///< for strings: allowed values (empty: any)
};

class ParamSchema {
 public:
  static ParamSpec spec(const std::string& name, ParamType type, std::optional<ParamValue> def,
                        const std::string& unit, const std::string& doc) {
    ParamSpec s;
    s.name = name;
    s.type = type;
    s.default_value = std::move(def);
    s.unit = unit;
    s.doc = doc;
    return s;
  }
  ParamSchema& add(const std::string& name, bool def, const std::string& doc) {
    return push(spec(name, ParamType::Bool, ParamValue(def), "", doc));
  }
  ParamSchema& add(const std::string& name, int def, const std::string& unit, const std::string& doc) {
    return push(spec(name, ParamType::Int, ParamValue(static_cast<std::int64_t>(def)), unit, doc));
  }
  ParamSchema& add(const std::string& name, double def, const std::string& unit, const std::string& doc) {
    return push(spec(name, ParamType::Double, ParamValue(def), unit, doc));
  }
  ParamSchema& add(const std::string& name, const char* def, const std::string& doc,
                   std::vector<std::string> choices = {}) {
    ParamSpec s = spec(name, ParamType::String, ParamValue(std::string(def)), "", doc);
    s.choices = std::move(choices);
    return push(s);
  }
  ParamSchema& add(const std::string& name, const std::vector<double>& def, const std::string& unit,
                   const std::string& doc, int size = -1) {
    ParamSpec s = spec(name, ParamType::DoubleList, ParamValue(def), unit, doc);
    s.list_size = size;
    return push(s);
  }
  ParamSchema& add(const std::string& name, const std::vector<std::string>& def, const std::string& doc) {
    return push(spec(name, ParamType::StringList, ParamValue(def), "", doc));
  }
  /// A key the user must give.
  ParamSchema& required(const std::string& name, ParamType type, const std::string& unit, const std::string& doc) {
    return push(spec(name, type, std::nullopt, unit, doc));
  }
  ParamSchema& push(ParamSpec s) {
    specs_.push_back(std::move(s));
    return *this;
  }

  const std::vector<ParamSpec>& specs() const { return specs_; }
  const ParamSpec* find(const std::string& name) const {
    for (const auto& s : specs_)
      if (s.name == name) return &s;
    return nullptr;
  }

 private:
  std::vector<ParamSpec> specs_;
};

/// Validated values for one plugin instance (every declared key is present).
class Params {
 public:
  Params() = default;
  explicit Params(std::string instance) : instance_(std::move(instance)) {}

  template <class T>
  T get(const std::string& name) const {
    auto it = values_.find(name);
    if (it == values_.end())
      throw Error("plugin '" + instance_ + "' asked for undeclared parameter '" + name + "'");
    if constexpr (std::is_same_v<T, int>) {
      return static_cast<int>(std::get<std::int64_t>(it->second));
    } else if constexpr (std::is_same_v<T, double>) {
      if (auto* i = std::get_if<std::int64_t>(&it->second)) return static_cast<double>(*i);
      return std::get<double>(it->second);
    } else {
      return std::get<T>(it->second);
    }
  }
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  /// True when the user wrote the key (not defaulted).
  bool given(const std::string& name) const { return given_.count(name) > 0; }

  void set(const std::string& name, ParamValue v, bool given) {
    values_[name] = std::move(v);
    if (given) given_[name] = true;
  }
  const std::string& instance() const { return instance_; }
  const std::map<std::string, ParamValue>& values() const { return values_; }

 private:
  std::string instance_;
  std::map<std::string, ParamValue> values_;
  std::map<std::string, bool> given_;
};

}  // namespace dvio
