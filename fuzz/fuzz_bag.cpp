// libFuzzer target: the ROS1 bag source (sources/src/bag.cpp, ros_msg.cpp) on arbitrary
// connections and messages.  The input is a list of messages separated by "\n---8<---\n", each
//   topic '\n' type '\n' message definition '\n%%\n' serialized message bytes
// (what a bag stores per connection and per message; fuzz_bag_seed turns a bag into this form);
// a definition of "=" repeats the topic's previous one, which keeps the seeds small.
// They are written as an uncompressed bag with rosbag_storage, 10 ms apart in receive time, and
// the bag is opened without a topics: section (its own /dvio/meta, standard topics) and read
// through: every stream, the camera images, the ground truth.  So dvio's part of bag reading is
// fuzzed — the definition parser, the decoder, the adapters, the image conversion, the meta text,
// the stamps — on a well-formed container (fuzz_bag_container mutates the container itself).
// Besides "only dvio::Error", the readers' promises are checked: IMU stamps strictly increase,
// every stamp is finite.
#include <map>

#include "dvio/sources/sources.hpp"
#include "fuzz_bag_read.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  const std::string sep = "\n---8<---\n", defend = "\n%%\n";
  const std::string path = (dvio::fuzz::scratch() / "fuzz.bag").string();
  // The bag: one message per block; a block without its four parts is left out.
  try {
    dvio::sources::BagWriter w(path, "none");
    const std::int64_t t0 = 1700000000LL * 1000000000LL;
    long n = 0;
    std::map<std::string, std::string> defs;
    for (size_t at = 0; at <= all.size();) {
      size_t end = all.find(sep, at);
      if (end == std::string::npos) end = all.size();
      const std::string b = all.substr(at, end - at);
      at = end + sep.size();
      const size_t l1 = b.find('\n');
      const size_t l2 = l1 == std::string::npos ? l1 : b.find('\n', l1 + 1);
      const size_t d = l2 == std::string::npos ? l2 : b.find(defend, l2 + 1);
      if (d == std::string::npos) continue;
      const std::string topic = b.substr(0, l1), type = b.substr(l1 + 1, l2 - l1 - 1);
      std::string def = b.substr(l2 + 1, d - l2 - 1);
      if (def == "=") def = defs[topic];
      defs[topic] = def;
      const std::vector<std::uint8_t> msg(b.begin() + static_cast<long>(d + defend.size()), b.end());
      w.write(topic, type, def, t0 + 10000000LL * n++, msg);
    }
    w.close();
  } catch (const std::exception&) {
    return 0;  // rosbag_storage refuses the names (not the reader under test)
  }

  dvio::fuzz::readWholeBag(path);
  return 0;
}
