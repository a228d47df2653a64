// The clones, the calibration and variables() hand out pointers to const.
#include "dvio/state.hpp"
void f(const dvio::State& s, const dvio::KernelAccess& key) {
  s.clones().begin()->second->setPose(key, dvio::Quat::Identity(), dvio::Vec3::Zero());
}
