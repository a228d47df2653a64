// Logging service handed to plugins by the kernel (messages carry the instance name and time).
#pragma once

#include <sstream>
#include <string>

#include "dvio/visibility.hpp"

namespace dvio {

enum class LogLevel { Debug = 0, Info = 1, Warn = 2, Error = 3, Off = 4 };

class DVIO_VISIBLE Logger {
 public:
  virtual ~Logger() = default;
  virtual void log(LogLevel level, const std::string& who, const std::string& msg) = 0;
  virtual LogLevel level() const = 0;
  bool enabled(LogLevel l) const { return l >= level(); }
};

/// A number in fixed notation with `prec` decimals, for log lines and messages (the one
/// formatter of plugins, which have no fmt).
inline std::string fmtNum(double v, int prec = 3) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(prec);
  s << v;
  return s.str();
}

}  // namespace dvio
