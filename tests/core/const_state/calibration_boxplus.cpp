#include "dvio/state.hpp"
void f(const dvio::State& s, const dvio::KernelAccess& key) {
  s.calibration().begin()->second->boxplus(key, Eigen::Vector3d::Zero());
}
