// The one chi-square table of dvio: quantiles of the chi-square distribution (Boost.Math), cached
// per degrees of freedom, for one percentile.  The kernel's update gate (filter.chi2_percentile)
// and a plugin's own per-feature test (visual_msckf) both use it.
#pragma once

#include <boost/math/distributions/chi_squared.hpp>
#include <vector>

namespace dvio {

class Chi2Table {
 public:
  explicit Chi2Table(double percentile = 0.95) : percentile_(percentile) {}
  double percentile() const { return percentile_; }
  /// The `percentile` quantile with `dof` degrees of freedom (0 for dof < 1).
  double quantile(int dof) {
    if (dof < 1) return 0.0;
    if (static_cast<int>(cache_.size()) <= dof) cache_.resize(static_cast<size_t>(dof) + 1, -1.0);
    double& q = cache_[static_cast<size_t>(dof)];
    if (q < 0.0) q = boost::math::quantile(boost::math::chi_squared(static_cast<double>(dof)), percentile_);
    return q;
  }

 private:
  double percentile_;
  std::vector<double> cache_;
};

}  // namespace dvio
