// Even with the kernel's passkey, a const state's variable is const.
#include "dvio/state.hpp"
void f(const dvio::State& s, const dvio::KernelAccess& key) { s.imu.q->setQuat(key, dvio::Quat::Identity()); }
