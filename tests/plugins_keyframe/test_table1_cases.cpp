// The case configs against the paper's Table I (issue 6): configs/caseNN.yaml lists exactly the
// plugins of row NN (visual_msckf, dvl_velocity, pressure, dvl_enhancer, keyframe; the IMU is always
// on), every plugin has the same parameters in every case that uses it, everything else (dataset,
// IMU noise, initializer, filter) is the same in all cases, and every case validates against the
// plugins' declared parameters.  The keyframe/enhancer cases (1-5, 7, 9) must exist; cases 6, 8, 10
// (written with the DVL and visual plugins) are checked as soon as they do.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "dvio/runtime/config.hpp"
#include "dvio/runtime/estimator.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kConfigs = std::string(DVIO_SOURCE_DIR) + "/configs";

/// Table I: case -> plugins it enables.
const std::map<int, std::set<std::string>>& tableI() {
  static const std::map<int, std::set<std::string>> t = {
      {1, {"visual_msckf", "dvl_velocity", "pressure", "dvl_enhancer", "keyframe"}},
      {2, {"visual_msckf", "dvl_velocity", "pressure", "keyframe"}},
      {3, {"visual_msckf", "dvl_velocity", "pressure", "dvl_enhancer"}},
      {4, {"visual_msckf", "dvl_velocity", "pressure"}},
      {5, {"visual_msckf", "dvl_velocity", "dvl_enhancer", "keyframe"}},
      {6, {"dvl_velocity", "pressure"}},
      {7, {"visual_msckf", "keyframe"}},
      {8, {"visual_msckf"}},
      {9, {"visual_msckf", "pressure", "keyframe"}},
      {10, {"visual_msckf", "pressure"}},
  };
  return t;
}

std::string casePath(int c) {
  char name[32];
  std::snprintf(name, sizeof name, "/case%02d.yaml", c);
  return kConfigs + name;
}

/// Order-independent rendering of a config subtree (maps sorted by key), for comparisons.
std::string canonical(const dvio::ConfigNode& n) {
  switch (n.kind) {
    case dvio::ConfigNode::Kind::Null: return "~";
    case dvio::ConfigNode::Kind::Scalar: return "'" + n.scalar + "'";
    case dvio::ConfigNode::Kind::Seq: {
      std::string s = "[";
      for (const auto& e : n.seq) s += canonical(e) + ",";
      return s + "]";
    }
    case dvio::ConfigNode::Kind::Map: {
      std::vector<std::pair<std::string, std::string>> kv;
      for (const auto& [k, v] : n.map) kv.emplace_back(k, canonical(v));
      std::sort(kv.begin(), kv.end());
      std::string s = "{";
      for (const auto& [k, v] : kv) s += k + ":" + v + ",";
      return s + "}";
    }
  }
  return "?";
}

std::vector<int> existingCases() {
  std::vector<int> out;
  for (const auto& [c, plugins] : tableI())
    if (fs::exists(casePath(c))) out.push_back(c);
  return out;
}

TEST(TableICases, EveryKeyframeAndEnhancerCaseExists) {
  for (int c : {1, 2, 3, 4, 5, 7, 9}) EXPECT_TRUE(fs::exists(casePath(c))) << casePath(c);
}

TEST(TableICases, EachCaseListsExactlyTheRowsPlugins) {
  for (int c : existingCases()) {
    const dvio::RunConfig cfg = dvio::loadRunConfig(casePath(c), {});
    std::set<std::string> types;
    for (const auto& p : cfg.plugins) {
      EXPECT_EQ(p.instance, p.type) << casePath(c) << ": one instance per plugin, named after it";
      types.insert(p.type);
    }
    EXPECT_EQ(types, tableI().at(c)) << casePath(c);
  }
}

TEST(TableICases, ParametersAreIdenticalAcrossCases) {
  std::map<std::string, std::pair<int, std::string>> plugin_sections;  // type -> (first case, canonical)
  std::pair<int, std::string> rest{0, ""};
  const std::vector<int> cases = existingCases();
  ASSERT_GE(cases.size(), 7u);
  for (int c : cases) {
    const dvio::RunConfig cfg = dvio::loadRunConfig(casePath(c), {});
    for (const auto& p : cfg.plugins) {
      const std::string s = canonical(p.section);
      auto [it, fresh] = plugin_sections.emplace(p.type, std::make_pair(c, s));
      if (!fresh) {
        EXPECT_EQ(s, it->second.second) << "plugins." << p.type << " differs between case " << it->second.first
                                        << " and case " << c;
      }
    }
    // Everything but the plugin list and the output file names is shared.
    dvio::ConfigNode root = dvio::loadConfigFile(casePath(c));
    root.erase("plugins");
    root.erase("output");
    const std::string s = canonical(root);
    if (rest.first == 0) {
      rest = {c, s};
    } else {
      EXPECT_EQ(s, rest.second) << "the shared settings differ between case " << rest.first << " and case " << c;
    }
  }
}

TEST(TableICases, EveryCaseValidatesAgainstThePluginDeclarations) {
  dvio::StderrLogger log(dvio::LogLevel::Error);
  for (int c : existingCases()) {
    // Loads every plugin library and checks each section against its declared parameters (unknown
    // keys, types, choices); no data is opened.
    EXPECT_NO_THROW({ dvio::Estimator est(dvio::loadRunConfig(casePath(c), {}), log); }) << casePath(c);
  }
}

}  // namespace
