// fuzz_bag_seed IN.bag OUT: writes the messages of a ROS1 bag in fuzz_bag's input form (topic,
// type, definition — "=" when it repeats the topic's previous one — and bytes per message, in bag
// order), to make seeds from real recordings.
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: fuzz_bag_seed IN.bag OUT\n");
    return 2;
  }
  rosbag::Bag bag;
  bag.open(argv[1], rosbag::bagmode::Read);
  rosbag::View view(bag);
  std::string out;
  std::map<std::string, std::string> defs;
  const std::string sep = "\n---8<---\n";
  for (const rosbag::MessageInstance& m : view) {
    std::vector<std::uint8_t> buf(m.size());
    ::ros::serialization::OStream os(buf.data(), static_cast<uint32_t>(buf.size()));
    m.write(os);
    const std::string def = m.getMessageDefinition();
    const bool same = defs.count(m.getTopic()) && defs[m.getTopic()] == def;
    defs[m.getTopic()] = def;
    const std::string block = m.getTopic() + "\n" + m.getDataType() + "\n" + (same ? std::string("=") : def) +
                              "\n%%\n" + std::string(buf.begin(), buf.end());
    if (block.find(sep) != std::string::npos) {
      std::fprintf(stderr, "%s: a message holds the block separator\n", m.getTopic().c_str());
      return 1;
    }
    out += (out.empty() ? "" : sep) + block;
  }
  std::ofstream(argv[2], std::ios::binary) << out;
  return 0;
}
