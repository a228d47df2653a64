// Subcommands of the `dvio` binary (PRODUCT.md §3).  Each file cmd_<name>.cpp adds one; main.cpp
// adds the common options (common_options.hpp) to each.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "common_options.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/source.hpp"

namespace dvio::app {

/// Returns the process exit code (0 ok, 1 failed run / rejected input); UsageError -> 2.
using Action = std::function<int()>;

struct Command {
  CLI::App* sub = nullptr;
  Action run;
};

/// --config and --set of the commands that read a recording without running a case (info,
/// convert, deadreckon): the config's `topics:` section maps a bag's topics as `dvio run` does.
struct TopicsCli {
  std::string config;
  std::vector<std::string> sets;
};
void addTopicsOptions(CLI::App* sub, TopicsCli& o);

/// Opens `source` for those commands; the topics mapping it reads through is kept in `storage`.
SourcePtr openForTools(const std::string& source, const TopicsCli& topics, ConfigNode& storage);

Command addRunCommand(CLI::App& app, GlobalOptions& g);
Command addPluginsCommand(CLI::App& app, GlobalOptions& g);
Command addSimCommand(CLI::App& app, GlobalOptions& g);
Command addEvalCommand(CLI::App& app, GlobalOptions& g);
Command addMatrixCommand(CLI::App& app, GlobalOptions& g);
Command addSweepCommand(CLI::App& app, GlobalOptions& g);
Command addInfoCommand(CLI::App& app, GlobalOptions& g);
Command addConvertCommand(CLI::App& app, GlobalOptions& g);
Command addDeadReckonCommand(CLI::App& app, GlobalOptions& g);

}  // namespace dvio::app
