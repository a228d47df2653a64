// Subcommands of the `dvio` binary (PRODUCT.md §3).  Each file cmd_<name>.cpp adds one.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace dvio::app {

/// Returns the process exit code (0 ok, 1 failed run / rejected input); UsageError -> 2.
using Action = std::function<int()>;

struct Command {
  CLI::App* sub = nullptr;
  Action run;
};

/// Options every subcommand shares.
struct GlobalOptions {
  bool quiet = false;
  std::string log_level = "info";
};

Command addRunCommand(CLI::App& app, GlobalOptions& g);
Command addPluginsCommand(CLI::App& app, GlobalOptions& g);
Command addSimCommand(CLI::App& app, GlobalOptions& g);
Command addEvalCommand(CLI::App& app, GlobalOptions& g);
Command addMatrixCommand(CLI::App& app, GlobalOptions& g);
Command addSweepCommand(CLI::App& app, GlobalOptions& g);
Command addInfoCommand(CLI::App& app, GlobalOptions& g);
Command addConvertCommand(CLI::App& app, GlobalOptions& g);
Command addDeadReckonCommand(CLI::App& app, GlobalOptions& g);

/// Registers in-process dataset schemes (synthetic:...) — defined with the simulator command.
void registerBuiltinDatasetSchemes();

}  // namespace dvio::app
