// libFuzzer target: the meta.yaml reader on arbitrary bytes.
#include "dvio/sources/folder.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = dvio::fuzz::writeFile("meta.yaml", std::string(reinterpret_cast<const char*>(data), size));
  dvio::fuzz::expectOnlyDvioErrors([&] { (void)dvio::readMeta(path); });
  return 0;
}
