// Errors that reach the user as one sentence.  InputError: a file, line and key/field at fault
// (exit 1); UsageError: command-line misuse (exit 2); RunError: the run failed (diverged ...).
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

/// The filter could not go on (non-finite state, negative covariance, divergence guard).
class DVIO_VISIBLE RunError : public Error {
 public:
  RunError(double t, const std::string& reason)
      : Error("failed at t = " + std::to_string(t) + " s: " + reason), time(t), reason(reason) {}
  double time;
  std::string reason;
};

}  // namespace dvio
