// Registration of the recording sources (the dataset folder among them) with the kernel's registry, and `dvio info`'s summary.
#include "dvio/sources/sources.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "bag.hpp"
#include "dvio/error.hpp"
#include "dvio/gap_detector.hpp"
#include "dvio/sources/folder.hpp"
#include "source_util.hpp"

namespace dvio::sources {

namespace fs = std::filesystem;

SourcePtr openBag(const std::string& path, const SourceOptions& options) {
  return std::make_unique<BagSource>(path, options);
}

std::vector<BagTopicInfo> bagTopics(const Source& src) {
  std::vector<BagTopicInfo> out;
  const auto* bag = dynamic_cast<const BagSource*>(&src);
  if (!bag) return out;
  const auto bind = bag->bindings();
  for (const BagTopic& t : bag->topics()) {
    BagTopicInfo i{t.topic, t.type, "", static_cast<long>(t.count)};
    for (const auto& [stream, topic] : bind)
      if (topic == t.topic) i.stream += (i.stream.empty() ? "" : ", ") + stream;
    out.push_back(i);
  }
  return out;
}

void registerRecordingSources() {
  SourceKind euroc;
  euroc.name = "EuRoC/ASL folder";
  euroc.scheme = "euroc";
  euroc.probe = [](const std::string& p) { return isEurocFolder(p); };
  euroc.open = [](const std::string& p, const SourceOptions&) { return openEuroc(p); };
  registerSourceKind(euroc);

  SourceKind bag;
  bag.name = "ROS1 bag";
  bag.scheme = "bag";
  bag.probe = [](const std::string& p) {
    std::error_code ec;
    return fs::path(p).extension() == ".bag" && !fs::is_directory(p, ec);
  };
  bag.open = [](const std::string& p, const SourceOptions& o) { return openBag(p, o); };
  registerSourceKind(bag);

  FolderStream wl;
  wl.file = "dvl_a50.jsonl";
  wl.types = {mtype::kDvl, mtype::kDvlBeams};
  wl.format = "Water Linked JSON lines";
  wl.open = [](const std::string& path, const DatasetMeta& meta, const std::string& type,
               const std::function<void(const std::string&)>& note) {
    JsonLogOptions o;
    o.note = note;
    auto it = meta.extra.find("dvl_a50.skip_bad_lines");
    if (it != meta.extra.end()) {
      if (it->second != "true" && it->second != "false")
        throw InputError(fmt::format("{}: key 'extra.dvl_a50.skip_bad_lines' should be true or false but is '{}'.",
                                     (fs::path(path).parent_path() / "meta.yaml").string(), it->second));
      o.skip_bad_lines = it->second == "true";
    }
    return openWaterLinkedJson(path, type, meta.time_origin_ns, o);
  };
  registerFolderStream(wl);

  // Last: it takes any folder, after the kinds that recognise a folder by its content.
  registerSourceKind(folderSourceKind());
}

std::vector<StreamSummary> summarize(const Source& src) {
  std::vector<StreamSummary> out;
  auto finish = [](StreamSummary& s, std::vector<double>& dts) {
    if (dts.empty()) return;
    // The kernel's dropout rule (GapRule with the 1 s floor of the slower streams).
    const GapRule rule{10.0, 1.0};
    s.median_dt = GapRule::period(dts);
    const double thr = rule.threshold(s.median_dt);
    for (double x : dts)
      if (GapRule::isGap(x, thr)) {
        ++s.gaps;
        s.longest_gap = std::max(s.longest_gap, x);
      }
  };
  for (const StreamInfo& info : src.streams()) {
    StreamSummary s;
    s.type = info.type;
    s.where = info.where;
    s.format = info.format;
    std::vector<double> dts;
    double prev = std::numeric_limits<double>::quiet_NaN();
    auto add = [&](double t) {
      if (s.count == 0) s.first = t;
      if (!std::isnan(prev)) {
        if (t <= prev) ++s.out_of_order;
        else dts.push_back(t - prev);
      }
      prev = t;
      s.last = std::max(s.last, t);
      ++s.count;
    };
    if (info.type == kImuStream) {
      ImuReaderPtr r = src.openImu();
      ImuSample x;
      while (r->next(x)) add(x.t);
    } else {
      StreamReaderPtr r = src.openStream(info.type);
      if (!r) continue;
      while (MeasurementPtr m = r->next()) {
        add(m->t);
        if (const auto* d = dynamic_cast<const DvlVelocity*>(m.get()); d && !d->valid) ++s.invalid;
      }
    }
    finish(s, dts);
    out.push_back(s);
  }
  return out;
}

}  // namespace dvio::sources
