// SDK version and ABI stamp. A plugin records DVIO_SDK_ABI_MAJOR at build time (see plugin.hpp);
// the loader refuses a plugin whose major differs from the host's.
#pragma once

#define DVIO_VERSION_MAJOR 4
#define DVIO_VERSION_MINOR 0
#define DVIO_VERSION_PATCH 0
#define DVIO_VERSION_STRING "4.0.0"

// Bump on any change to an SDK class layout or virtual table (3: first estimates in every
// variable, dvio 2.0; 5: the const state, the kernel's passkey and Plugin::bind, dvio 4.0).
#ifndef DVIO_SDK_ABI_MAJOR
#define DVIO_SDK_ABI_MAJOR 5
#endif
