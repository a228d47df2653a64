// libFuzzer target: the ROS1 bag container (sources/src/bag_file.cpp, issue 24).  The input is a
// whole bag file — version line, bag header, chunks with their headers and index data records,
// connection and chunk info records — written as it is and opened through the bag source, which
// checks every record, offset and index entry against the file before it reads anything; a bag
// without index (an input cut short) is read chunk by chunk.  Then everything is read through as
// fuzz_bag does.  The seeds (corpus/bag_container/) are tiny bags: lz4, bz2 and uncompressed
// chunks, and one cut off inside its last chunk.
#include "fuzz_bag_read.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = dvio::fuzz::writeFile(
      "container.bag", std::string(reinterpret_cast<const char*>(data), size));
  dvio::fuzz::readWholeBag(path);
  return 0;
}
