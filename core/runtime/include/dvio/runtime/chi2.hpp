// Chi-square gate (Boost.Math quantiles, cached per degrees of freedom).
#pragma once

#include <map>
#include <utility>

namespace dvio {

class Chi2Gate {
 public:
  /// Quantile of the chi-square distribution with `dof` degrees of freedom at `percentile`.
  double quantile(int dof, double percentile);

 private:
  std::map<std::pair<int, long long>, double> cache_;
};

}  // namespace dvio
