// Test-only library with the ABI stamp but no factory symbol.
#include <boost/dll/alias.hpp>

#include "dvio/version.hpp"

namespace nofactory {
inline int abi() { return DVIO_SDK_ABI_MAJOR; }
}  // namespace nofactory
BOOST_DLL_ALIAS(nofactory::abi, dvio_plugin_abi)
