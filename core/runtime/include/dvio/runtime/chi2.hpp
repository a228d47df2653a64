// The kernel's chi-square gate: one dvio::Chi2Table (dvio/chi2.hpp) per percentile asked for
// (the configured filter.chi2_percentile, or a plugin's UpdateOptions::chi2_percentile).
#pragma once

#include <cmath>
#include <map>

#include "dvio/chi2.hpp"

namespace dvio {

class Chi2Gate {
 public:
  /// Quantile of the chi-square distribution with `dof` degrees of freedom at `percentile`.
  double quantile(int dof, double percentile) {
    const long long key = std::llround(percentile * 1e9);
    auto it = tables_.find(key);
    if (it == tables_.end()) it = tables_.emplace(key, Chi2Table(percentile)).first;
    return it->second.quantile(dof);
  }

 private:
  std::map<long long, Chi2Table> tables_;
};

}  // namespace dvio
