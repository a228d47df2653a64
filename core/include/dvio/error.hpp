// Errors that reach the user as one sentence.  InputError: a file, line and key/field at fault
// (exit 1); UsageError: command-line misuse (exit 2); RunError: the run failed (diverged ...);
// NotApplicableError: the case needs a stream the recording lacks (exit 3).
#pragma once

#include <stdexcept>
#include <string>

#include "dvio/visibility.hpp"

namespace dvio {

class DVIO_VISIBLE Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad input: config, dataset file, plugin library.  The message names file, line and key.
class DVIO_VISIBLE InputError : public Error {
 public:
  using Error::Error;
};

class DVIO_VISIBLE UsageError : public Error {
 public:
  using Error::Error;
};

/// The case does not apply to the recording: one of its sensor plugins subscribes only to streams
/// the recording does not have (the visual MSCKF on a survey without a camera).  Not a failure of
/// the case, and not bad input either: `dvio run` exits 3, `dvio matrix` shows "n/a (reason)".
class DVIO_VISIBLE NotApplicableError : public InputError {
 public:
  NotApplicableError(const std::string& message, const std::string& short_reason)
      : InputError(message), reason(short_reason) {}
  std::string reason;  ///< "no camera in seg2"
};
/// The filter could not go on (non-finite state, negative covariance, divergence guard).
class DVIO_VISIBLE RunError : public Error {
 public:
  RunError(double t, const std::string& reason)
      : Error("failed at t = " + std::to_string(t) + " s: " + reason), time(t), reason(reason) {}
  double time;
  std::string reason;
};

}  // namespace dvio
