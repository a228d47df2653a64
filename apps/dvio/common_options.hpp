// The options that mean the same on every subcommand that takes them (issue 25 item 6), declared
// here once rather than on each command with its own wording and meaning:
//
//   -q, --quiet      no progress lines, no info-level log messages and no notes saying which file
//                    was written; what the command found (the run summary, the tables, a baseline
//                    verdict), every warning and every error still print.
//   --log-level L    the lowest level of log messages printed on stderr: debug, info (the default),
//                    warn, error or off; --quiet raises it to warn.  matrix and sweep hand it on to
//                    their runs (each run's stderr.log).
//   --strict         warnings fail: exit 1 when the run ends "ok, with warnings" or the recording is
//                    damaged (run).
//   --json FILE      the result as JSON, written to FILE, the human-readable output still on
//                    stdout; FILE "-": on stdout in its place (run, eval, deadreckon).
//
// And for every option: dashes and underscores are alike (--align-window, --align_window), and a
// mistyped subcommand or option gets the closest real one named (main.cpp).
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "dvio/log.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace dvio::app {

/// The common options of the subcommand that was given (only one is parsed per process).
struct GlobalOptions {
  bool quiet = false;
  std::string log_level;  ///< "" when --log-level was not given (info)
};

/// Declares -q/--quiet and --log-level on `sub`, bound to `g`.
void addCommonOptions(CLI::App* sub, GlobalOptions& g);

/// The level of log messages to print: --log-level (default info), at least warn with --quiet.
LogLevel logLevel(const GlobalOptions& g);

/// True when progress lines are drawn: not --quiet, and stdout is a terminal (a log file or pipe
/// gets none).
bool showProgress(const GlobalOptions& g);

/// Declares --strict on `sub`.
void addStrictOption(CLI::App* sub, bool& strict);

/// Declares --json FILE on `sub`: `json` is "" when not given, "-" for stdout, else the file.
void addJsonOption(CLI::App* sub, std::string& json);

/// Where --json sends the JSON.  A file is opened at construction, so that an unwritable path
/// fails before the work starts, and written whole (atomically, as every output) by write().
class JsonOutput {
 public:
  JsonOutput() = default;
  explicit JsonOutput(const std::string& option);
  /// --json was given.
  bool wanted() const { return stdout_ || file_.isOpen(); }
  /// The JSON goes to stdout, in place of the human-readable output.
  bool toStdout() const { return stdout_; }
  void write(const std::string& json);
  /// Drops a file not written (the command failed).
  void abandon();

 private:
  bool stdout_ = false;
  StreamedFile file_;
};

/// argv without the program name, each "--option_name[=value]" spelt "--option-name[=value]" (the
/// value untouched; nothing after a bare "--"), so that both spellings reach the same option and
/// --help shows each option once.
std::vector<std::string> normalisedArguments(int argc, char** argv);

/// After CLI11 failed to parse: "dvio: unknown subcommand 'rn'; did you mean 'run'?" or "dvio run:
/// unknown option '--qiet'; did you mean '--quiet'?" when the failure is a word that names
/// nothing; "" when it is another failure (CLI11's own message says it).
std::string unknownNameMessage(const CLI::App& app);

}  // namespace dvio::app
