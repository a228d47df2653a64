// Kernel::state() is the plugin's only way to the state: const, so no covariance to write.
#include "dvio/kernel.hpp"
void f(dvio::Kernel& k, const dvio::KernelAccess& key) { k.state().mutableCovariance(key)(0, 0) = 1.0; }
