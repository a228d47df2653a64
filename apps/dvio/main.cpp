// dvio: one binary for every case (PRODUCT.md §3).
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <exception>
#include <iostream>
#include <vector>

#include "commands.hpp"
#include "common_options.hpp"
#include "dvio/error.hpp"
#include "dvio/sim/synthetic_scheme.hpp"
#include "dvio/sources/sources.hpp"
#include "dvio/version.hpp"

namespace {
/// The exit code of one of dvio's errors (docs/reliability.md).
int exitCodeOf(const dvio::Error& e) {
  // Command-line misuse, a --set value included: whatever is wrong with a value given on the
  // command line is thrown as a UsageError where it is found (dvio::failAt, Params::invalid).
  if (dynamic_cast<const dvio::UsageError*>(&e)) return 2;
  // The case needs a stream the recording lacks: neither a failure nor bad input.
  if (dynamic_cast<const dvio::NotApplicableError*>(&e)) return 3;
  // InputError (rejected input), RunError (a failed run) and the rest of dvio's errors.
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace dvio::app;
  CLI::App app{"dvio: visual-DVL-inertial odometry (MSCKF kernel with run-time plugins)"};
  app.set_version_flag("--version", DVIO_VERSION_STRING);
  app.require_subcommand(1);
  GlobalOptions g;

  std::vector<Command> commands;
  commands.push_back(addRunCommand(app, g));
  commands.push_back(addPluginsCommand(app, g));
  commands.push_back(addSimCommand(app, g));
  commands.push_back(addEvalCommand(app, g));
  commands.push_back(addMatrixCommand(app, g));
  commands.push_back(addSweepCommand(app, g));
  commands.push_back(addInfoCommand(app, g));
  commands.push_back(addConvertCommand(app, g));
  commands.push_back(addDeadReckonCommand(app, g));
  for (auto& c : commands) addCommonOptions(c.sub, g);

  try {
    std::vector<std::string> args = normalisedArguments(argc, argv);
    std::reverse(args.begin(), args.end());  // CLI11 takes the arguments last first
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    // A word that names nothing ("dvio rn", "--qiet") is said with the closest name; CLI11 alone
    // would say "A subcommand is required" or "The following argument was not expected".
    const std::string unknown = e.get_exit_code() == 0 ? std::string() : unknownNameMessage(app);
    if (!unknown.empty()) {
      std::cerr << unknown << "\n";
      return 2;
    }
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  dvio::sim::registerSyntheticScheme();        // synthetic:SCENARIO?seed=N...
  dvio::sources::registerRecordingSources();  // bags, EuRoC folders, dvl_a50.jsonl
  try {
    for (auto& c : commands)
      if (c.sub && c.sub->parsed()) return c.run();
  } catch (const dvio::Error& e) {
    std::cerr << "dvio: " << e.what() << "\n";
    return exitCodeOf(e);
  } catch (const std::exception& e) {
    std::cerr << "dvio: internal error: " << e.what() << "\n";
    return 1;
  }
  return 2;
}
