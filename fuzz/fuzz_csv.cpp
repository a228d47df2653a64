// libFuzzer target: the dataset CSV reader (dvio/csv.hpp) on arbitrary bytes, with the IMU
// file's columns (the reader is the same for every file of the format).
#include <vector>

#include "dvio/csv.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = dvio::fuzz::writeFile("imu.csv", std::string(reinterpret_cast<const char*>(data), size));
  dvio::fuzz::expectOnlyDvioErrors([&] {
    dvio::CsvReader r(path, {"t", "wx", "wy", "wz", "ax", "ay", "az"});
    std::vector<double> v;
    // Bounded: each next() consumes at least one line of a finite file.
    while (r.next(v)) {
      if (v.size() != 7) std::abort();
    }
  });
  return 0;
}
