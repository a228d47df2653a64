// A plugin cannot make the kernel's passkey (private, user-provided constructor: not an aggregate).
#include "dvio/state.hpp"
void f(dvio::State& s) { s.imu.q->setIndex(dvio::KernelAccess{}, 7); }
