// dvio: one binary for every case (PRODUCT.md §3).
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <vector>

#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/sources/sources.hpp"
#include "dvio/version.hpp"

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

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  registerBuiltinDatasetSchemes();
  dvio::sources::registerRecordingSources();  // bags, EuRoC folders, dvl_a50.jsonl
  try {
    for (auto& c : commands)
      if (c.sub && c.sub->parsed()) return c.run();
  } catch (const dvio::UsageError& e) {
    // Command-line misuse, a --set value included: whatever is wrong with a value given on the
    // command line is thrown as a UsageError where it is found (dvio::failAt, Params::invalid).
    std::cerr << "dvio: " << e.what() << "\n";
    return 2;
  } catch (const dvio::NotApplicableError& e) {
    // The case needs a stream the recording lacks: neither a failure nor bad input (exit 3).
    std::cerr << "dvio: " << e.what() << "\n";
    return 3;
  } catch (const dvio::Error& e) {
    // InputError (rejected input), RunError (a failed run) and the rest of dvio's errors.
    std::cerr << "dvio: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "dvio: internal error: " << e.what() << "\n";
    return 1;
  }
  return 2;
}
