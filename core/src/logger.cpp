#include <fmt/format.h>

#include <cstdio>

#include "dvio/error.hpp"
#include "dvio/runtime/estimator.hpp"

namespace dvio {

LogLevel parseLogLevel(const std::string& s) {
  if (s == "debug") return LogLevel::Debug;
  if (s == "info") return LogLevel::Info;
  if (s == "warn" || s == "warning") return LogLevel::Warn;
  if (s == "error") return LogLevel::Error;
  if (s == "off" || s == "quiet") return LogLevel::Off;
  throw UsageError(fmt::format("--log-level '{}' is not one of debug, info, warn, error, off.", s));
}

void StderrLogger::log(LogLevel level, const std::string& who, const std::string& msg) {
  static const char* names[] = {"debug", "info", "warn", "error", "off"};
  std::string line = clock_ ? fmt::format("[{:9.2f} s] {}: {}", *clock_, who, msg) : fmt::format("{}: {}", who, msg);
  history_.push_back(fmt::format("{} {}", names[static_cast<int>(level)], line));
  if (level < level_) return;
  std::fprintf(stderr, "%s%s\n", level >= LogLevel::Warn ? (level == LogLevel::Warn ? "warning: " : "error: ") : "",
               line.c_str());
}

}  // namespace dvio
