// The summary `dvio run` prints: initialization, per-stream counts, updates, plugin figures, ATE.
#pragma once

#include <string>

#include "dvio/eval/evaluate.hpp"
#include "dvio/runtime/estimator.hpp"

namespace dvio::app {

std::string fs_basename(const std::string& path);
std::string formatRunReport(const std::string& config, const std::string& source, const std::string& traj,
                            const RunSummary& sum, const eval::EvalResult* ate);
void writeRunJson(const std::string& path, const std::string& config, const std::string& source,
                  const RunSummary& sum, const eval::EvalResult* ate);

}  // namespace dvio::app
