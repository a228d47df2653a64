// `dvio plugins [--describe NAME]`: what can be loaded, with roles, versions and parameters.
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/plugin_loader.hpp"

namespace dvio::app {

namespace {
std::string valueText(const ParamValue& v) {
  struct V {
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const { return fmt::format("{:g}", d); }
    std::string operator()(const std::string& s) const { return s.empty() ? "\"\"" : s; }
    std::string operator()(const std::vector<double>& l) const {
      std::string o = "[";
      for (size_t i = 0; i < l.size(); ++i) o += (i ? ", " : "") + fmt::format("{:g}", l[i]);
      return o + "]";
    }
    std::string operator()(const std::vector<std::string>& l) const {
      std::string o = "[";
      for (size_t i = 0; i < l.size(); ++i) o += (i ? ", " : "") + l[i];
      return o + "]";
    }
  };
  return std::visit(V{}, v);
}
std::string rolesText(const std::vector<Role>& roles) {
  std::string o;
  for (auto r : roles) o += (o.empty() ? "" : ",") + std::string(toString(r));
  return o;
}
}  // namespace

Command addPluginsCommand(CLI::App& app, GlobalOptions& g) {
  (void)g;
  auto describe = std::make_shared<std::string>();
  auto path = std::make_shared<std::vector<std::string>>();
  CLI::App* sub = app.add_subcommand("plugins", "List loadable plugins with their roles, versions and parameters");
  sub->add_option("--describe", *describe, "Print the parameter declarations of one plugin");
  sub->add_option("--plugin-path", *path, "Extra folders searched first (like the config's plugin_path)");
  Command c;
  c.sub = sub;
  c.run = [describe, path]() -> int {
    PluginLoader loader(*path);
    if (!describe->empty()) {
      auto p = loader.create(*describe);
      const PluginInfo info = p->info();
      ParamSchema schema;
      p->declare(schema);
      std::cout << fmt::format("{} {} — {}\n  roles: {}\n  library: {}\n\n", info.name, info.version, info.description,
                               rolesText(info.roles), loader.locate(*describe));
      std::cout << fmt::format("  {:<24} {:<13} {:<18} {:<10} {:<20} {}\n", "parameter", "type", "default", "unit",
                               "range", "meaning");
      for (const auto& s : schema.specs()) {
        std::string range = rangeText(s);
        if (!s.unit.empty() && range.size() > s.unit.size()) range.resize(range.size() - s.unit.size() - 1);
        std::cout << fmt::format("  {:<24} {:<13} {:<18} {:<10} {:<20} {}\n", s.name, toString(s.type),
                                 s.default_value ? valueText(*s.default_value) : "(required)", s.unit.empty() ? "-" : s.unit,
                                 range.empty() ? "-" : range,
                                 s.doc + (s.choices.empty() ? "" : " [" + valueText(s.choices) + "]"));
      }
      return 0;
    }
    const auto libs = loader.discover();
    std::cout << fmt::format("{:<16} {:<9} {:<30} {:<7} {}\n", "plugin", "version", "roles", "params", "library");
    int bad = 0;
    for (const auto& l : libs) {
      try {
        auto p = loader.createFromFile(l.path, l.name);
        const PluginInfo info = p->info();
        ParamSchema schema;
        p->declare(schema);
        std::cout << fmt::format("{:<16} {:<9} {:<30} {:<7} {}\n", l.name, info.version, rolesText(info.roles),
                                 schema.specs().size(), l.path);
      } catch (const InputError& e) {
        ++bad;
        std::cout << fmt::format("{:<16} {:<9} {:<30} {:<7} {}\n", l.name, "-", "(not loadable)", "-", e.what());
      }
    }
    if (libs.empty()) {
      std::string dirs;
      for (const auto& d : loader.searchPath()) dirs += (dirs.empty() ? "" : ", ") + d;
      std::cout << "no plugins found in: " << dirs << "\n";
    }
    return 0;
  };
  return c;
}

}  // namespace dvio::app
