// The one strict reader of dvio's YAML files: meta.yaml (docs/dataset.md), scenario files
// (configs/scenarios), the run config (docs/config.md) and its `topics:` section.  A YamlSection
// is one map of such a file: it remembers the keys it was asked for, so that finish() can reject
// every other key, and its typed getters reject wrong values.  Every error is one sentence naming
// the file, the line and the dotted key:
//
//   meta.yaml:8: unknown key 'camera.fz' (did you mean 'fx'?).
//   meta.yaml:7: key 'camera.fx' should be a finite number but is 'wide'.
//   meta.yaml: required key 'rates' is missing.
//
// It reads the located tree of config.hpp (ConfigNode), so a value given on the command line
// (`--set`) is named as such and its errors are usage errors (failAt).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "dvio/runtime/config.hpp"

namespace YAML {
class Node;
}

namespace dvio {

/// A parsed YAML document as a located tree (keys must be names and appear once).
ConfigNode configNodeFromYaml(const YAML::Node& yaml, const std::string& file);
/// Reads `path` as a located tree: "PATH: cannot open WHAT." when it cannot be read (`what`: "the
/// dataset description"), "PATH:LINE: not valid YAML: ...." for a syntax error.
ConfigNode readYamlFile(const std::string& path, const std::string& what);
/// The same for a text; errors name `origin`.
ConfigNode readYamlText(const std::string& text, const std::string& origin);

class YamlSection {
 public:
  /// `node` null or `~`: an absent section, whose every key takes its default.  Otherwise it must
  /// be a map.  `path` is its dotted key ("" the file's top level), `file` names the file in
  /// messages about an absent section.  `given` (optional) receives, for every key read that has
  /// a value, where it was given (DatasetMeta::given).
  YamlSection(const ConfigNode* node, std::string path, std::string file,
              std::map<std::string, std::string>* given = nullptr);

  std::string keyPath(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }
  bool present() const { return n_ && n_->isMap(); }
  /// file:line of the section (the file when the section is absent).
  std::string where() const;
  /// file:line of key k's value (the section's when k is absent).
  std::string where(const std::string& k) const;
  const ConfigNode* node() const { return n_; }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }

  /// Key k's value, nullptr when absent or `~`; k is known from now on.
  const ConfigNode* raw(const std::string& k);
  bool has(const std::string& k) { return raw(k) != nullptr; }
  /// Key k's node as written, `~` included (nullptr when absent); k is known from now on.  For
  /// readers where `~` is a value to judge, not an absent key (the run config).
  const ConfigNode* entry(const std::string& k);

  [[noreturn]] void missing(const std::string& k) const;
  /// "WHERE: key 'path.k' WHAT." at key k (`what` without the final full stop).
  [[noreturn]] void fail(const std::string& k, const std::string& what) const;

  /// A finite number (`def` when absent; absent and `required`: missing()).
  double num(const std::string& k, double def, bool required = false);
  double positive(const std::string& k, double def, bool required = false);
  double nonNegative(const std::string& k, double def);
  std::int64_t integer(const std::string& k, std::int64_t def);
  /// true/false, yes/no, on/off (any capitalisation YAML allows), y/n, 1/0.
  bool flag(const std::string& k, bool def);
  /// A scalar; one of `choices` when given.
  std::string str(const std::string& k, const std::string& def, const std::vector<std::string>& choices = {});
  /// A list of `size` numbers (any length when size < 0); `def` when absent.
  std::vector<double> nums(const std::string& k, const std::vector<double>& def, int size = -1,
                           bool required = false);
  /// A section's figures at once, each key given with where its value goes (holding the default)
  /// and its bound: the declarative form of num / positive / nonNegative, read in order.
  enum class Bound { Any, Positive, NonNegative };
  struct Number {
    const char* key;
    double* value;
    Bound bound = Bound::Any;
  };
  void numbers(std::initializer_list<Number> numbers);
  /// The map under k (absent: an absent section; absent and `required`: missing()).
  YamlSection sub(const std::string& k, bool required = false);
  /// Rejects every key of the section that was not asked for.
  void finish() const;

  /// A value as a finite number / a list of numbers, `kp` naming it in errors.
  double asNum(const ConfigNode& v, const std::string& kp) const;
  std::vector<double> asNums(const ConfigNode& v, const std::string& kp, int size) const;

 private:
  const ConfigNode* n_;
  std::string path_, file_;
  std::map<std::string, std::string>* given_;
  std::set<std::string> known_;
};

}  // namespace dvio
