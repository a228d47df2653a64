// Control: what a plugin may do with a const state, with the same flags and include paths as the
// snippets that must fail (so that a broken include path cannot make those "fail" for nothing).
#include "dvio/kernel.hpp"
#include "dvio/linearization.hpp"
#include "dvio/state.hpp"

double readOnly(const dvio::State& s, dvio::Kernel& k) {
  dvio::Linearization lin(3);
  lin.add(s.imu.q, Eigen::Matrix3d::Identity());  // a read-only handle is a Linearization key
  lin.add(k.state().imu.v, Eigen::Matrix3d::Identity());
  double sum = s.imu.q->R().trace() + s.imu.p->value().norm() + s.imu.q->index();
  for (const auto& [t, c] : s.clones()) sum += t + c->p().norm();
  for (const auto& v : s.variables()) sum += v->size();
  return sum;
}
