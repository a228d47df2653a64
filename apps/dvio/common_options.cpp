// The common options and the command-line spelling rules of `dvio` (common_options.hpp).
#include "common_options.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <iostream>

#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/estimator.hpp"

namespace dvio::app {

void addCommonOptions(CLI::App* sub, GlobalOptions& g) {
  sub->add_flag("-q,--quiet", g.quiet,
                "No progress lines, no info logs, no notes on which file was written; results, warnings and errors "
                "still print");
  sub->add_option("--log-level", g.log_level, "Lowest level of log messages on stderr: debug, info, warn, error, off")
      ->type_name("LEVEL")
      ->default_str("info")
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            try {
              parseLogLevel(v);  // the one list of levels, core's
            } catch (const UsageError& e) {
              return e.what();
            }
            return "";
          },
          ""));  // the help text lists the levels
}

LogLevel logLevel(const GlobalOptions& g) {
  const LogLevel l = g.log_level.empty() ? LogLevel::Info : parseLogLevel(g.log_level);
  return g.quiet ? std::max(l, LogLevel::Warn) : l;
}

bool showProgress(const GlobalOptions& g) { return !g.quiet && ::isatty(STDOUT_FILENO); }

void addStrictOption(CLI::App* sub, bool& strict) {
  sub->add_flag("--strict", strict,
                "Warnings fail: exit 1 when the run ends 'ok, with warnings' (an update plugin far from a consistent "
                "filter) or the recording is damaged");
}

void addJsonOption(CLI::App* sub, std::string& json) {
  // Always with a value: an optional one would take the next word, `dvio run --json case.yaml`
  // would write the JSON over the config and then miss it.
  sub->add_option("--json", json,
                  "Write the result as JSON to FILE, the human-readable output still on stdout; FILE '-': the "
                  "JSON on stdout in its place")
      ->type_name("FILE");
}

JsonOutput::JsonOutput(const std::string& option) {
  if (option == "-")
    stdout_ = true;
  else if (!option.empty())
    file_ = StreamedFile(option, "JSON output");
}

void JsonOutput::write(const std::string& json) {
  std::string text = json;
  while (!text.empty() && text.back() == '\n') text.pop_back();
  if (stdout_) {
    std::cout << text << "\n";
  } else if (file_.isOpen()) {
    file_.line(text, false);
    file_.finish();
  }
}

void JsonOutput::abandon() {
  if (file_.isOpen()) file_.abandon();
}

std::vector<std::string> normalisedArguments(int argc, char** argv) {
  std::vector<std::string> out;
  bool options_end = false;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--") options_end = true;
    if (!options_end && a.size() > 2 && a.compare(0, 2, "--") == 0) {
      const std::size_t end = std::min(a.find('='), a.size());
      std::replace(a.begin() + 2, a.begin() + static_cast<std::ptrdiff_t>(end), '_', '-');
    }
    out.push_back(std::move(a));
  }
  return out;
}

namespace {

/// "unknown option '--qiet'; did you mean '--quiet'?" for the first word of `app`'s own that
/// CLI11 left over and that looks like an option; "" when there is none.
std::string unknownOption(const CLI::App& app) {
  for (const std::string& w : app.remaining()) {
    if (w.size() < 2 || w[0] != '-') continue;
    const std::string name = w.substr(0, w.find('='));
    std::vector<std::string> names;
    for (const CLI::Option* o : app.get_options()) {
      if (!o->nonpositional()) continue;
      for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
      for (const std::string& s : o->get_snames()) names.push_back("-" + s);
    }
    const std::string hint = didYouMean(name, names);
    return hint.empty() ? fmt::format("unknown option '{}' (`{} --help` lists the options).", name,
                                      app.get_parent() ? "dvio " + app.get_name() : std::string("dvio"))
                        : fmt::format("unknown option '{}'; did you mean '{}'?", name, hint);
  }
  return "";
}

}  // namespace

std::string unknownNameMessage(const CLI::App& app) {
  const std::vector<const CLI::App*> given = app.get_subcommands([](const CLI::App* s) { return s->parsed(); });
  for (const CLI::App* sub : given) {
    const std::string m = unknownOption(*sub);
    if (!m.empty()) return "dvio " + sub->get_name() + ": " + m;
  }
  // No subcommand given: a word that is not an option is the mistyped subcommand (`dvio evl
  // --gt a.tum`: '--gt' is unknown only because 'evl' is).
  for (const std::string& w : app.remaining()) {
    if (!given.empty() || (!w.empty() && w[0] == '-')) continue;
    std::vector<std::string> names;
    for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; })) names.push_back(s->get_name());
    const std::string hint = didYouMean(w, names);
    if (!hint.empty()) return fmt::format("dvio: unknown subcommand '{}'; did you mean '{}'?", w, hint);
    std::string all;
    for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
    return fmt::format("dvio: unknown subcommand '{}' (the subcommands: {}).", w, all);
  }
  const std::string m = unknownOption(app);
  return m.empty() ? "" : "dvio: " + m;
}

}  // namespace dvio::app
