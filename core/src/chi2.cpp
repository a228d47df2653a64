#include "dvio/runtime/chi2.hpp"

#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>

namespace dvio {

double Chi2Gate::quantile(int dof, double percentile) {
  const auto key = std::make_pair(dof, static_cast<long long>(std::llround(percentile * 1e9)));
  auto it = cache_.find(key);
  if (it != cache_.end()) return it->second;
  boost::math::chi_squared dist(static_cast<double>(dof));
  const double q = boost::math::quantile(dist, percentile);
  cache_.emplace(key, q);
  return q;
}

}  // namespace dvio
