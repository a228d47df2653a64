// `dvio convert SOURCE --out DIR` writes any source as a dataset folder (docs/dataset.md);
// `--to bag` writes a ROS1 bag with standard message types instead, so tests and users can make
// bags without ROS.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "dvio/camera_frame.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sources/sources.hpp"

namespace dvio::app {

namespace {
struct ConvertOptions {
  std::string source, out, to = "dir", compression = "lz4";
  TopicsCli topics;
  int jobs = 1;
  int chunk_kb = 768;
};
}  // namespace

Command addConvertCommand(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<ConvertOptions>();
  CLI::App* sub = app.add_subcommand("convert", "Write any source as a dataset folder or a ROS1 bag");
  sub->add_option("source", o->source, "Dataset folder, PATH.bag, EuRoC folder (euroc:PATH) or synthetic: URI")
      ->required();
  sub->add_option("--out", o->out, "Output dataset folder, or the .bag file with --to bag")->required();
  sub->add_option("--to", o->to, "Output format")->check(CLI::IsMember({"dir", "bag"}));
  sub->add_option("--compression", o->compression, "Bag chunk compression")->check(CLI::IsMember({"lz4", "bz2", "none"}));
  sub->add_option("--chunk-kb", o->chunk_kb, "Bag chunk size before compression, KiB (rosbag record's --chunksize)")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  addTopicsOptions(sub, o->topics);
  sub->add_option("-j,--jobs", o->jobs, "Threads writing images")->check(CLI::Range(1, 256));
  return {sub, [o, &g]() -> int {
    ConfigNode topics;
    SourcePtr src = openForTools(o->source, o->topics, topics);
    if (o->to == "bag") {
      if (std::filesystem::path(o->out).extension() != ".bag")
        throw UsageError(fmt::format("--out '{}' should end in .bag with --to bag.", o->out));
      sources::BagWriteOptions bo;
      bo.compression = o->compression;
      bo.chunk_bytes = static_cast<std::uint32_t>(o->chunk_kb) * 1024u;
      sources::writeBag(*src, o->out, bo);
    } else {
      Dataset ds = readAll(*src);
      // Frames get paths in the new folder (a bag's frames have none, an EuRoC folder's are elsewhere).
      auto it = ds.streams.find(mtype::kCamera);
      if (it != ds.streams.end()) {
        long k = 0;
        for (auto& m : it->second) {
          auto f = std::static_pointer_cast<const CameraFrame>(m);
          m = std::make_shared<CameraFrame>(f->t, fmt::format("images/{:06d}.png", k++), [f]() { return f->image(); });
        }
      }
      DatasetWriteOptions wo;
      wo.write_images = true;
      wo.jobs = o->jobs;
      writeDatasetDirectory(ds, o->out, wo);
    }
    if (!g.quiet) std::cout << fmt::format("wrote {} ({})\n", o->out, o->to == "bag" ? "ROS1 bag, " + o->compression : "dataset folder");
    return 0;
  }};
}

}  // namespace dvio::app
