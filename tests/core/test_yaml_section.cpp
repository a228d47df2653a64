// The one strict YAML section reader (yaml_section.hpp) that meta.yaml, scenario files, the run
// config and its `topics:` section are read with: unknown keys with did-you-mean and file:line,
// wrong types, missing required keys; and the gap rule (gap_detector.hpp GapRule) on analytic
// stamp sequences.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/gap_detector.hpp"
#include "dvio/runtime/yaml_section.hpp"

using namespace dvio;

namespace {

template <class F>
std::string inputErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

const char* kText =
    "name: rig\n"        // 1
    "rates:\n"           // 2
    "  imu: 100\n"       // 3
    "  dvl: fast\n"      // 4
    "camera:\n"          // 5
    "  fx: 400\n"        // 6
    "  fz: 3\n"          // 7
    "count: 2.5\n";      // 8

TEST(YamlSection, UnknownKeyNamesFileLineAndSuggests) {
  const ConfigNode root = readYamlText(kText, "meta.yaml");
  YamlSection top(&root, "", "meta.yaml");
  YamlSection camera = top.sub("camera");
  EXPECT_EQ(camera.num("fx", 0.0), 400.0);
  camera.num("fy", 1.0);
  EXPECT_EQ(inputErrorOf([&] { camera.finish(); }), "meta.yaml:7: unknown key 'camera.fz' (did you mean 'fx'?).");
  // Nothing close: no suggestion.
  YamlSection t2(&root, "", "meta.yaml");
  t2.raw("rates");
  t2.raw("camera");
  t2.raw("count");
  EXPECT_EQ(inputErrorOf([&] { t2.finish(); }), "meta.yaml:1: unknown key 'name'.");
}

TEST(YamlSection, WrongTypesAndMissingKeys) {
  const ConfigNode root = readYamlText(kText, "meta.yaml");
  YamlSection top(&root, "", "meta.yaml");
  YamlSection rates = top.sub("rates", true);
  EXPECT_EQ(rates.positive("imu", 1.0, true), 100.0);
  EXPECT_EQ(inputErrorOf([&] { rates.num("dvl", 1.0); }),
            "meta.yaml:4: key 'rates.dvl' should be a finite number but is 'fast'.");
  EXPECT_EQ(inputErrorOf([&] { rates.num("camera", 0.0, true); }), "meta.yaml:2: required key 'rates.camera' is missing.");
  EXPECT_EQ(inputErrorOf([&] { top.integer("count", 0); }), "meta.yaml:8: key 'count' should be an integer but is '2.5'.");
  EXPECT_EQ(inputErrorOf([&] { top.nums("name", {}, 3); }), "meta.yaml:1: key 'name' should be a list of 3 numbers.");
  EXPECT_EQ(inputErrorOf([&] { top.sub("noise", true); }), "meta.yaml:1: required key 'noise' is missing.");
  EXPECT_EQ(inputErrorOf([&] { top.sub("name"); }), "meta.yaml:1: 'name' should be a map of keys.");
  // An absent section takes every default and has no keys to reject.
  YamlSection absent = top.sub("environment");
  EXPECT_EQ(absent.num("gravity", 9.81), 9.81);
  EXPECT_NO_THROW(absent.finish());
  // Errors of a value given on the command line are usage errors.
  ConfigNode cli = readYamlText("rate: -1\n", "--set imu.rate");
  cli.find("rate")->command_line = true;
  YamlSection s(&cli, "imu", "--set imu.rate");
  EXPECT_THROW(s.positive("rate", 1.0), UsageError);
}

TEST(YamlSection, SyntaxErrorsNameTheLine) {
  EXPECT_NE(inputErrorOf([] { readYamlText("a: {b: 1\n", "x.yaml"); }).find("x.yaml:"), std::string::npos);
  EXPECT_NE(inputErrorOf([] { readYamlText("a: 1\na: 2\n", "x.yaml"); }).find("x.yaml:2: duplicate key 'a'"),
            std::string::npos);
  EXPECT_NE(inputErrorOf([] { readYamlFile("/nonexistent/meta.yaml", "the dataset description"); })
                .find("/nonexistent/meta.yaml: cannot open the dataset description"),
            std::string::npos);
}

// ------------------------------------------------------------------ GapRule
std::vector<double> stepsOf(const std::vector<double>& t) { return GapRule::firstSteps(t, t.size(), [](double x) { return x; }); }

TEST(GapRule, RegularStampsHaveNoGap) {
  std::vector<double> t;
  for (int i = 0; i <= 100; ++i) t.push_back(0.01 * i);
  const std::vector<double> steps = stepsOf(t);
  EXPECT_NEAR(GapRule::period(steps), 0.01, 1e-12);
  const GapRule imu{10.0, 0.0};
  const double thr = imu.thresholdOfSteps(steps);
  EXPECT_NEAR(thr, 0.1, 1e-12);
  for (double s : steps) EXPECT_FALSE(GapRule::isGap(s, thr));
}

TEST(GapRule, OneGapIsFoundAndTheFloorHolds) {
  // 100 Hz with a 0.5 s hole after sample 50.
  std::vector<double> t;
  for (int i = 0; i <= 100; ++i) t.push_back(0.01 * i + (i > 50 ? 0.5 : 0.0));
  const std::vector<double> steps = stepsOf(t);
  const double thr = GapRule{10.0, 0.0}.thresholdOfSteps(steps);
  int gaps = 0;
  for (double s : steps) gaps += GapRule::isGap(s, thr);
  EXPECT_EQ(gaps, 1);
  // The slower streams' rule: at least 1 s, so the same hole is no dropout.
  const double slow = GapRule{10.0, 1.0}.thresholdOfSteps(steps);
  EXPECT_DOUBLE_EQ(slow, 1.0);
  for (double s : steps) EXPECT_FALSE(GapRule::isGap(s, slow));
  // No steps: the floor; a threshold of 0 judges nothing.
  EXPECT_DOUBLE_EQ((GapRule{10.0, 1.0}.thresholdOfSteps({})), 1.0);
  EXPECT_FALSE(GapRule::isGap(5.0, 0.0));
}

TEST(GapRule, JitterDoesNotMoveTheMedianPeriod) {
  // 4 Hz stamps jittered by ±20 ms, alternately (the median of the steps is 0.25 s; an odd count).
  std::vector<double> t;
  for (int i = 0; i <= 40; ++i) t.push_back(0.25 * i + (i % 2 ? 0.02 : -0.02));
  const std::vector<double> steps = stepsOf(t);  // 0.29, 0.21, 0.29, ...: 20 of each
  EXPECT_NEAR(GapRule::period(steps), 0.29, 1e-12);  // the upper median of an even count
  EXPECT_NEAR((GapRule{10.0, 1.0}.thresholdOfSteps(steps)), 2.9, 1e-12);
  // The same rule as the kernel's dropout threshold (time_sanity.hpp silenceThreshold).
  EXPECT_DOUBLE_EQ((GapRule{10.0, 1.0}.thresholdOfSteps({0.25, 0.25, 0.25, 3.0, 0.25})), 2.5);
}

}  // namespace
