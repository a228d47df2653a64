// Declared parameter ranges (issue 17, item 2): every numeric parameter of every plugin built in
// this tree declares a physically sensible range that holds its default; a value outside it is a
// file:line error naming the key and the range; the kernel's own keys likewise.
#include <gtest/gtest.h>

#include <cmath>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "dvio/runtime/config.hpp"
#include "dvio/runtime/plugin_loader.hpp"

namespace fs = std::filesystem;
using namespace dvio;

namespace {
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(ParamRanges, EveryNumericPluginParameterHasARangeHoldingItsDefault) {
  PluginLoader loader({DVIO_BUILD_PLUGIN_DIR});
  const auto libs = loader.discover();
  ASSERT_GE(libs.size(), 6u) << "expected the plugins of this tree in " << DVIO_BUILD_PLUGIN_DIR;
  int checked = 0;
  for (const auto& l : libs) {
    auto p = loader.createFromFile(l.path, l.name);
    ParamSchema s;
    p->declare(s);
    for (const auto& spec : s.specs()) {
      if (spec.type != ParamType::Int && spec.type != ParamType::Double && spec.type != ParamType::DoubleList) continue;
      ++checked;
      ASSERT_TRUE(spec.min && spec.max) << l.name << "." << spec.name
                                        << " declares no range: add s.range(\"" << spec.name
                                        << "\", lo, hi) to its declare() (docs/reliability.md)";
      EXPECT_TRUE(std::isfinite(*spec.min) && std::isfinite(*spec.max)) << l.name << "." << spec.name;
      if (!spec.default_value) continue;
      // The default must pass its own range check.
      ConfigNode n;
      n.file = "defaults";
      EXPECT_NO_THROW(checkRange(spec, *spec.default_value, n, spec.name)) << l.name << "." << spec.name;
    }
  }
  EXPECT_GT(checked, 60);
}

TEST(ParamRanges, OutOfRangeValuesAreFileLineErrorsNamingTheRange) {
  ParamSchema s;
  s.add("rate", 10.0, "Hz", "a rate").range("rate", 0.1, 1000.0);
  s.add("n", 3, "", "a count").range("n", 1.0, 10.0);
  s.add("v", std::vector<double>{1, 2, 3}, "m", "a list", 3).range("v", -5.0, 5.0);
  const ConfigNode root = parseConfigText("p:\n  rate: 1e308\n", "c.yaml");
  EXPECT_EQ(errorOf([&] { validateParams(s, root.find("p"), "p", "p", root); }),
            "c.yaml:2: key 'p.rate' is 1e+308 but must lie in [0.1, 1000] Hz.");
  const ConfigNode r2 = parseConfigText("p: { n: 11 }", "c.yaml");
  EXPECT_EQ(errorOf([&] { validateParams(s, r2.find("p"), "p", "p", r2); }),
            "c.yaml:1: key 'p.n' is 11 but must lie in [1, 10].");
  const ConfigNode r3 = parseConfigText("p: { v: [0, 6, 0] }", "c.yaml");
  EXPECT_EQ(errorOf([&] { validateParams(s, r3.find("p"), "p", "p", r3); }),
            "c.yaml:1: key 'p.v' element 1 is 6 but must lie in [-5, 5] m.");
  const ConfigNode r4 = parseConfigText("p: { rate: nan }", "c.yaml");
  EXPECT_NE(errorOf([&] { validateParams(s, r4.find("p"), "p", "p", r4); }).find("must lie in [0.1, 1000] Hz"),
            std::string::npos);
  // The bounds are included.
  const ConfigNode r5 = parseConfigText("p: { rate: 1000, n: 1, v: [-5, 5, 0] }", "c.yaml");
  EXPECT_NO_THROW(validateParams(s, r5.find("p"), "p", "p", r5));
  EXPECT_EQ(rangeText(*s.find("rate")), "[0.1, 1000] Hz");
  EXPECT_THROW(s.range("nothere", 0, 1), Error);
  EXPECT_THROW(s.range("rate", 2, 1), Error);
}

TEST(ParamRanges, KernelKeysHaveRanges) {
  const fs::path dir = fs::temp_directory_path() / ("dvio_ranges_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string c = (dir / "c.yaml").string();
  std::ofstream(c) << "output:\n  rate: 1e308\n";
  EXPECT_EQ(errorOf([&] { loadRunConfig(c, {}); }),
            fs::weakly_canonical(c).string() + ":2: key 'output.rate' is 1e+308 but must lie in [0.001, 10000] Hz.");
  std::ofstream(c) << "filter: { max_velocity: 5 }\n";
  // filter.gravity=-1 is not silently ignored.
  EXPECT_EQ(errorOf([&] { loadRunConfig(c, {"filter.gravity=-1"}); }),
            "--set filter.gravity: key 'filter.gravity' is -1 but must lie in [9.7, 9.9] m/s^2.");
  EXPECT_DOUBLE_EQ(loadRunConfig(c, {"filter.gravity=9.81"}).filter.gravity, 9.81);
  EXPECT_NE(errorOf([&] { loadRunConfig(c, {"imu.gyro_noise=0"}); }).find("key 'imu.gyro_noise' is 0 but must lie in"),
            std::string::npos);
  for (const auto& spec : kernelParamSpecs()) {
    ASSERT_TRUE(spec.min && spec.max) << spec.name;
    EXPECT_LT(*spec.min, *spec.max) << spec.name;
  }
  // The documented defaults lie inside.
  const RunConfig def;
  for (const auto& [key, v] : std::vector<std::pair<std::string, double>>{
           {"filter.chi2_percentile", def.filter.chi2_percentile}, {"filter.chi2_multiplier", def.filter.chi2_multiplier},
           {"filter.max_velocity", def.filter.max_velocity}, {"filter.max_position_sigma", def.filter.max_position_sigma},
           {"output.rate", def.output.rate}}) {
    bool found = false;
    for (const auto& spec : kernelParamSpecs())
      if (spec.name == key) {
        found = true;
        EXPECT_TRUE(v >= *spec.min && v <= *spec.max) << key;
      }
    EXPECT_TRUE(found) << key;
  }
  fs::remove_all(dir);
}
