// Parameter declarations.  Each plugin declares its parameters (name, type, default, unit, one-line
// doc); the host validates the plugin's YAML section against them (unknown keys, wrong types,
// missing required keys are errors with file and line) and hands the plugin typed values.  The
// same declarations print with `dvio plugins --describe NAME`.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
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
  /// Physically sensible range of a number (each element of a list), bounds included; a value
  /// outside it is a file:line error before the plugin sees it (issue 17: no value may make a
  /// loop run forever or a product overflow).  Unset: any finite number.
  std::optional<double> min, max;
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

  /// Declares the range [lo, hi] of the numeric parameter `name` (declared before):
  ///     s.add("sigma", 0.05, "m/s", "...");
  ///     s.range("sigma", 1e-6, 10.0);
  ParamSchema& range(const std::string& name, double lo, double hi) {
    for (auto& s : specs_)
      if (s.name == name) {
        if (s.type != ParamType::Int && s.type != ParamType::Double && s.type != ParamType::DoubleList)
          throw Error("parameter '" + name + "' is not a number: it has no range");
        if (!(lo <= hi)) throw Error("parameter '" + name + "': range lower bound above the upper one");
        s.min = lo;
        s.max = hi;
        return *this;
      }
    throw Error("range for undeclared parameter '" + name + "'");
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

/// Validated values for one plugin instance (every declared key is present), with where each
/// came from, so that a plugin's own checks (a range, a relation between two keys) name the file,
/// line and key like the host's schema checks do:
///
///     if (!(v > 0.0)) throw p.invalid("sigma", "must be positive");
///     // configs/plugins/dvl.yaml:12: key 'plugins.dvl_velocity.sigma' must be positive.
class Params {
 public:
  Params() = default;
  /// `prefix` is the key path of the section ("plugins.dvl_velocity", "init"); empty: the instance.
  explicit Params(std::string instance, std::string prefix = {})
      : instance_(std::move(instance)), prefix_(prefix.empty() ? instance_ : std::move(prefix)) {}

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

  /// `where`: "file:line" of the value, or of the section when the value is a default;
  /// `command_line`: the value was given on the command line (--set).
  void set(const std::string& name, ParamValue v, bool given, std::string where = {}, bool command_line = false) {
    values_[name] = std::move(v);
    if (given) given_[name] = true;
    if (!where.empty()) where_[name] = std::move(where);
    if (command_line) command_line_[name] = true;
    else command_line_.erase(name);
  }
  /// Where the section itself was written (used for defaulted keys).
  void setSectionWhere(std::string where) { section_where_ = std::move(where); }

  const std::string& instance() const { return instance_; }
  const std::string& prefix() const { return prefix_; }
  const std::map<std::string, ParamValue>& values() const { return values_; }

  /// Full key path of a parameter: "plugins.dvl_velocity.sigma".
  std::string key(const std::string& name) const { return prefix_.empty() ? name : prefix_ + "." + name; }
  /// "file:line" the parameter's value came from ("" when the values were not read from a file).
  std::string where(const std::string& name) const {
    auto it = where_.find(name);
    return it != where_.end() ? it->second : section_where_;
  }
  /// The error for a value that fails a plugin's own check: one sentence
  /// "FILE:LINE: key 'PREFIX.NAME' PROBLEM." (`problem` without the final full stop).  It throws
  /// the error itself, of the type the value's origin calls for — a UsageError for a value given
  /// on the command line (--set), an InputError for one from a file — so that `throw invalid(...)`
  /// in a plugin exits with the right status (docs/reliability.md); it never returns.
  [[noreturn]] InputError invalid(const std::string& name, const std::string& problem) const {
    const std::string at = where(name);
    const std::string m = (at.empty() ? std::string() : at + ": ") + "key '" + key(name) + "' " + problem + ".";
    if (command_line_.count(name)) throw UsageError(m);
    throw InputError(m);
  }

  // Common checks; each returns the value or throws invalid(...).
  double positive(const std::string& name) const {
    const double v = get<double>(name);
    if (!(v > 0.0) || !(v < std::numeric_limits<double>::infinity()))
      throw invalid(name, "must be a positive number (got " + show(v) + ")");
    return v;
  }
  double nonNegative(const std::string& name) const {
    const double v = get<double>(name);
    if (!(v >= 0.0) || !(v < std::numeric_limits<double>::infinity()))
      throw invalid(name, "must be zero or positive (got " + show(v) + ")");
    return v;
  }
  double finite(const std::string& name) const {
    const double v = get<double>(name);
    if (!(std::abs(v) < std::numeric_limits<double>::infinity()))
      throw invalid(name, "must be a finite number (got " + show(v) + ")");
    return v;
  }
  /// Strictly between 0 and 1.
  double fraction(const std::string& name) const {
    const double v = get<double>(name);
    if (!(v > 0.0 && v < 1.0)) throw invalid(name, "must lie between 0 and 1 (got " + show(v) + ")");
    return v;
  }
  int atLeast(const std::string& name, int lo) const {
    const int v = get<int>(name);
    if (v < lo) throw invalid(name, "must be at least " + std::to_string(lo) + " (got " + std::to_string(v) + ")");
    return v;
  }
  /// A list of positive numbers (noise sigmas).
  std::vector<double> positiveList(const std::string& name) const {
    const auto v = get<std::vector<double>>(name);
    for (double x : v)
      if (!(x > 0.0) || !(x < std::numeric_limits<double>::infinity()))
        throw invalid(name, "must hold positive numbers only (found " + show(x) + ")");
    return v;
  }

  /// A number as a message shows it (shortest round form: 0.05, -1, 1e-06).
  static std::string show(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }

 private:
  std::string instance_;
  std::string prefix_;
  std::string section_where_;
  std::map<std::string, ParamValue> values_;
  std::map<std::string, bool> given_;
  std::map<std::string, std::string> where_;
  std::map<std::string, bool> command_line_;
};

}  // namespace dvio
