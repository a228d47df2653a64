#include "dvio/state.hpp"
void f(const dvio::State& s) { s.imu.q->setQuat(dvio::Quat::Identity()); }
