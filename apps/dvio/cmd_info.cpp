// `dvio info SOURCE`: what a recording holds, like `rosbag info`: its streams (and a bag's topics),
// message types, counts, rates, time span, gaps and out-of-order stamps.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/source.hpp"
#include "dvio/sources/sources.hpp"

namespace dvio::app {

namespace {
struct InfoOptions {
  std::string source;
  TopicsCli topics;
};

/// The config's `topics:` section (dvio info and convert read a bag with the run's mapping).
ConfigNode topicsOf(const std::string& config, const std::vector<std::string>& sets) {
  if (config.empty()) {
    if (!sets.empty()) throw UsageError("--set needs --config");
    return {};
  }
  ConfigNode root = loadConfigFile(config);
  for (const auto& s : sets) applyOverride(root, s);
  const ConfigNode* t = root.find("topics");
  return t ? *t : ConfigNode{};
}
}  // namespace

void addTopicsOptions(CLI::App* sub, TopicsCli& o) {
  sub->add_option("--config", o.config, "Config whose 'topics:' section maps a bag's topics to streams");
  sub->add_option("--set", o.sets, "Override a config key (with --config), e.g. topics.imu=/imu/data");
}

SourcePtr openForTools(const std::string& source, const TopicsCli& topics, ConfigNode& storage) {
  storage = topicsOf(topics.config, topics.sets);
  SourceOptions so;
  so.topics = storage.isNull() ? nullptr : &storage;
  so.need_meta = false;
  return openSource(source, so);
}

Command addInfoCommand(CLI::App& app, GlobalOptions& g) {
  (void)g;
  auto o = std::make_shared<InfoOptions>();
  CLI::App* sub = app.add_subcommand("info", "List what a recording holds: streams, types, counts, rates, gaps");
  sub->add_option("source", o->source, "Dataset folder, PATH.bag, EuRoC folder (euroc:PATH) or synthetic: URI")
      ->required();
  addTopicsOptions(sub, o->topics);
  return {sub, [o]() -> int {
    ConfigNode topics;
    SourcePtr src = openForTools(o->source, o->topics, topics);
    std::cout << fmt::format("source:   {} ({})\n", src->uri(), src->kind());
    // What a damaged recording lost (a bag without index, dropped messages), as `dvio run` says it.
    const std::vector<std::string> said = src->warnings();
    for (const std::string& w : said) std::cout << fmt::format("warning:  {}.\n", w);
    if (src->meta().time_origin_ns != 0)
      std::cout << fmt::format("t = 0 at: {} ns (time_origin_ns; stamps below are seconds after it)\n",
                               src->meta().time_origin_ns);
    const std::vector<sources::BagTopicInfo> topics_list = sources::bagTopics(*src);
    if (!topics_list.empty()) {
      std::cout << "topics:\n";
      for (const auto& t : topics_list)
        std::cout << fmt::format("  {:<28} {:>8} msgs  {:<44} {}\n", t.topic, t.count, t.type,
                                 t.stream.empty() ? std::string() : "-> " + t.stream);
    }
    const std::vector<sources::StreamSummary> ss = sources::summarize(*src);
    double first = NAN, last = NAN;
    std::cout << "streams:\n";
    std::cout << fmt::format("  {:<11} {:>8} {:>9} {:>11} {:>11} {:>5} {:>9} {:>6} {:>7}  {}\n", "stream", "count",
                             "rate Hz", "first s", "last s", "gaps", "longest s", "order", "invalid", "from");
    for (const auto& s : ss) {
      if (s.count > 0) {
        first = std::isnan(first) ? s.first : std::min(first, s.first);
        last = std::isnan(last) ? s.last : std::max(last, s.last);
      }
      std::cout << fmt::format("  {:<11} {:>8} {:>9.2f} {:>11.3f} {:>11.3f} {:>5} {:>9.2f} {:>6} {:>7}  {} ({})\n",
                               s.type, s.count, s.median_dt > 0 ? 1.0 / s.median_dt : 0.0, s.first, s.last, s.gaps,
                               s.longest_gap, s.out_of_order, s.invalid, s.where, s.format);
    }
    if (!std::isnan(first))
      std::cout << fmt::format("span:     {:.3f} s .. {:.3f} s ({:.1f} s)\n", first, last, last - first);
    const size_t gt = src->groundtruth().size();
    std::cout << fmt::format("ground truth: {}\n", gt ? fmt::format("{} poses", gt) : std::string("none"));
    // And what reading every stream through found (a file whose last line was cut off).
    for (const std::string& w : src->warnings())
      if (std::find(said.begin(), said.end(), w) == said.end()) std::cout << fmt::format("warning:  {}.\n", w);
    return 0;
  }};
}

}  // namespace dvio::app
