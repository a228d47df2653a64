// Config system: include merge order, --set overrides, unknown keys with suggestions, wrong types,
// missing includes, include cycles; every error names file and line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"

using namespace dvio;
namespace fs = std::filesystem;

namespace {
class ConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("dvio_cfg_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  template <class F>
  std::string errorOf(F&& f) {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};
}  // namespace

TEST_F(ConfigTest, IncludeIsMergedFirstAndIncludingFileOverrides) {
  write("common.yaml",
        "imu: { gyro_noise: 1.0e-4, accel_noise: 2.0e-3 }\n"
        "plugins:\n  dvl_velocity: { sigma: [0.1, 0.1, 0.1] }\n  pressure: {}\n"
        "output: { rate: 5 }\n");
  const std::string c = write("case.yaml",
                              "include: common.yaml\n"
                              "imu: { gyro_noise: 3.0e-4 }\n"
                              "plugins:\n  dvl_velocity: { sigma: [0.2, 0.2, 0.2] }\n");
  RunConfig rc = loadRunConfig(c, {});
  EXPECT_DOUBLE_EQ(rc.imu.gyro_noise, 3.0e-4);   // overridden
  EXPECT_DOUBLE_EQ(rc.imu.accel_noise, 2.0e-3);  // inherited
  EXPECT_DOUBLE_EQ(rc.output.rate, 5.0);
  ASSERT_EQ(rc.plugins.size(), 2u);
  const ConfigNode* sigma = rc.plugins[0].section.find("sigma");
  ASSERT_TRUE(sigma);
  EXPECT_EQ(sigma->seq[0].scalar, "0.2");
  EXPECT_EQ(rc.plugins[1].instance, "pressure");
}

TEST_F(ConfigTest, SetOverridesNestedKeysListsAndRemovesPlugins) {
  const std::string c = write("case.yaml",
                              "plugins:\n  dvl_velocity: { sigma: [0.1, 0.1, 0.1] }\n  keyframe: {}\n"
                              "  dvl_aft: { type: dvl_velocity }\n");
  RunConfig rc = loadRunConfig(c, {"imu.gyro_noise=1e-4", "plugins.dvl_velocity.sigma=[0.5, 0.6, 0.7]",
                                   "plugins.dvl_aft.sigma.1=0.9", "plugins.keyframe=~", "filter.chi2_percentile=0.99"});
  EXPECT_DOUBLE_EQ(rc.imu.gyro_noise, 1e-4);
  EXPECT_DOUBLE_EQ(rc.filter.chi2_percentile, 0.99);
  ASSERT_EQ(rc.plugins.size(), 2u);
  EXPECT_EQ(rc.plugins[0].section.find("sigma")->seq[2].scalar, "0.7");
  EXPECT_EQ(rc.plugins[1].type, "dvl_velocity");
  // dvl_aft had no sigma list: indexing into it is an error naming the path.
  const std::string e = errorOf([&] { loadRunConfig(c, {"plugins.dvl_velocity.sigma.5=1"}); });
  EXPECT_NE(e.find("plugins.dvl_velocity.sigma"), std::string::npos) << e;
  EXPECT_THROW(loadRunConfig(c, {"no_equals_sign"}), UsageError);
}

TEST_F(ConfigTest, ErrorTypeFollowsWhereTheValueCameFrom) {
  // Issue 24: the exit status comes from the error's type.  The same mistake written in a file
  // is an InputError (rejected input, exit 1) and given with --set a UsageError (exit 2); the
  // test looks at types only, not at any message's wording.
  const std::string ok = write("ok.yaml", "output: { rate: 5 }\n");
  const std::vector<std::pair<std::string, std::string>> mistakes = {
      {"output: { rate: 1e308 }\n", "output.rate=1e308"},     // outside the declared range
      {"output: { rate: fast }\n", "output.rate=fast"},       // wrong type
      {"filter: { gravty: 9.8 }\n", "filter.gravty=9.8"},     // unknown key
      {"filter: { imu_gap: maybe }\n", "filter.imu_gap=maybe"},  // not one of the choices
      {"output: { rate: [1,\n", "output.rate=[1,"},          // YAML syntax
  };
  int k = 0;
  for (const auto& [file_text, set] : mistakes) {
    SCOPED_TRACE(set);
    const std::string c = write("m" + std::to_string(k++) + ".yaml", file_text);
    EXPECT_THROW(loadRunConfig(c, {}), InputError);
    EXPECT_THROW(loadRunConfig(ok, {set}), UsageError);
  }
  // A --set that puts a good value over a bad file's leaves the file's error an InputError.
  const std::string bad = write("bad.yaml", "output: { rate: 1e308 }\nfilter: { gravty: 9.8 }\n");
  EXPECT_THROW(loadRunConfig(bad, {"output.rate=5"}), InputError);
}

TEST_F(ConfigTest, UnknownKeyNamesFileLineAndSuggestion) {
  const std::string c = write("case.yaml", "imu:\n  gyro_noise: 1e-4\n  gyro_nosie: 2e-4\n");
  const std::string e = errorOf([&] { loadRunConfig(c, {}); });
  EXPECT_NE(e.find("case.yaml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("imu.gyro_nosie"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'gyro_noise'"), std::string::npos) << e;
  const std::string c2 = write("top.yaml", "datset: foo\n");
  const std::string e2 = errorOf([&] { loadRunConfig(c2, {}); });
  EXPECT_NE(e2.find("top.yaml:1"), std::string::npos) << e2;
  EXPECT_NE(e2.find("did you mean 'dataset'"), std::string::npos) << e2;
}

TEST_F(ConfigTest, AListOrMapAsAKeyNamesFileAndLine) {
  // YAML takes "[a, b]: 1" as a map with a list for a key (fuzz_config's yaml_bad_conversion).
  const std::string c = write("case.yaml", "filter: {gravity: 9.8}\n[inc.yaml, case.yaml]: 1\n");
  const std::string e = errorOf([&] { loadRunConfig(c, {}); });
  EXPECT_NE(e.find("case.yaml:2: a key must be a name, not a list"), std::string::npos) << e;
}

TEST_F(ConfigTest, WrongTypeNamesFileLineAndKey) {
  const std::string c = write("case.yaml", "output:\n  rate: fast\n");
  const std::string e = errorOf([&] { loadRunConfig(c, {}); });
  EXPECT_NE(e.find("case.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("'output.rate' should be a number but is 'fast'"), std::string::npos) << e;
  // A wrong type from --set names the override.
  const std::string c2 = write("ok.yaml", "output: { rate: 5 }\n");
  const std::string e2 = errorOf([&] { loadRunConfig(c2, {"output.rate=[1,2]"}); });
  EXPECT_NE(e2.find("--set output.rate"), std::string::npos) << e2;
}

TEST_F(ConfigTest, MissingIncludeAndCycleAreErrorsWithFileAndLine) {
  const std::string c = write("case.yaml", "# a comment\ninclude: nothere.yaml\n");
  const std::string e = errorOf([&] { loadConfigFile(c); });
  EXPECT_NE(e.find("case.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("nothere.yaml"), std::string::npos) << e;
  write("a.yaml", "include: b.yaml\n");
  write("b.yaml", "x: 1\ninclude: a.yaml\n");
  const std::string e2 = errorOf([&] { loadConfigFile((dir_ / "a.yaml").string()); });
  EXPECT_NE(e2.find("include cycle"), std::string::npos) << e2;
  EXPECT_NE(e2.find("b.yaml:2"), std::string::npos) << e2;
  EXPECT_NE(e2.find("a.yaml -> b.yaml -> a.yaml"), std::string::npos) << e2;
}

TEST_F(ConfigTest, YamlSyntaxErrorHasLine) {
  const std::string c = write("bad.yaml", "imu:\n  gyro_noise: [1, 2\n");
  const std::string e = errorOf([&] { loadConfigFile(c); });
  EXPECT_NE(e.find("bad.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("YAML syntax error"), std::string::npos) << e;
}

TEST_F(ConfigTest, PluginParametersAreValidatedAgainstDeclarations) {
  const std::string c = write("case.yaml",
                              "plugins:\n  dvl_velocity:\n    sigma: [0.1, 0.1]\n    sigmaa: 1\n");
  ConfigNode root = loadConfigFile(c);
  const ConfigNode& sec = *root.find("plugins")->find("dvl_velocity");
  ParamSchema schema;
  schema.add("sigma", std::vector<double>{0.05, 0.05, 0.05}, "m/s", "velocity noise", 3)
      .add("estimate_scale", false, "estimate a DVL scale factor")
      .required(std::string("lever"), ParamType::DoubleList, "m", "lever arm");
  std::string e = errorOf([&] { validateParams(schema, &sec, "plugins.dvl_velocity", "dvl_velocity", root); });
  EXPECT_NE(e.find("case.yaml:4"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'sigma'"), std::string::npos) << e;

  ConfigNode sec2 = parseConfigText("{ sigma: [0.1, 0.1] }", "x.yaml");
  e = errorOf([&] { validateParams(schema, &sec2, "plugins.dvl_velocity", "dvl_velocity", root); });
  EXPECT_NE(e.find("needs 3 numbers but has 2"), std::string::npos) << e;
  ConfigNode sec3 = parseConfigText("{ sigma: [0.1, 0.1, 0.2] }", "x.yaml");
  e = errorOf([&] { validateParams(schema, &sec3, "plugins.dvl_velocity", "dvl_velocity", root); });
  EXPECT_NE(e.find("requires key 'lever'"), std::string::npos) << e;
  ConfigNode sec4 = parseConfigText("{ sigma: [0.1, 0.1, 0.2], lever: [0, 0, 1], estimate_scale: yes }", "x.yaml");
  Params p = validateParams(schema, &sec4, "plugins.dvl_velocity", "dvl_velocity", root);
  EXPECT_EQ(p.get<std::vector<double>>("sigma")[2], 0.2);
  EXPECT_TRUE(p.get<bool>("estimate_scale"));
  EXPECT_TRUE(p.given("lever"));
  ConfigNode sec5 = parseConfigText("{ sigma: [0.1, 0.1, 0.2], lever: [0, 0, 1], estimate_scale: 3 }", "x.yaml");
  e = errorOf([&] { validateParams(schema, &sec5, "plugins.dvl_velocity", "dvl_velocity", root); });
  EXPECT_NE(e.find("'plugins.dvl_velocity.estimate_scale' should be true or false but is '3'"), std::string::npos) << e;
}

// A plugin's own checks (Params::invalid and the checks built on it) name the file, the line the
// key is written on and the full key, read the way the estimator reads a section; a key left at its
// default points at the line of the section.
TEST_F(ConfigTest, PluginChecksNameFileLineAndKey) {
  const std::string c = write("case.yaml",
                              "# a run\n"                       // 1
                              "plugins:\n"                      // 2
                              "  dvl_aft:\n"                    // 3
                              "    type: dvl_velocity\n"        // 4
                              "    max_speed: -1\n"             // 5
                              "    sigma: [0.1, 0.0, 0.1]\n");  // 6
  const ConfigNode root = loadConfigFile(c);
  const std::string file = fs::weakly_canonical(c).string();
  const ConfigNode& sec = *root.find("plugins")->find("dvl_aft");
  ParamSchema schema;
  schema.add("max_speed", 5.0, "m/s", "sentinel speed")
      .add("sigma", std::vector<double>{0.05, 0.05, 0.05}, "m/s", "noise", 3)
      .add("scale", 1.0, "", "scale factor");
  const Params p = validateParams(schema, &sec, "plugins.dvl_aft", "dvl_aft", root);
  EXPECT_EQ(p.key("max_speed"), "plugins.dvl_aft.max_speed");
  EXPECT_EQ(p.where("max_speed"), file + ":5");
  EXPECT_EQ(errorOf([&] { throw p.invalid("max_speed", "must exceed min_speed"); }),
            file + ":5: key 'plugins.dvl_aft.max_speed' must exceed min_speed.");
  // A value from a file is rejected input; the type says so, not the text.
  EXPECT_THROW(p.positive("max_speed"), InputError);
  std::string e = errorOf([&] { p.positive("max_speed"); });
  EXPECT_EQ(e, file + ":5: key 'plugins.dvl_aft.max_speed' must be a positive number (got -1).");
  e = errorOf([&] { p.positiveList("sigma"); });
  EXPECT_EQ(e.rfind(file + ":6: key 'plugins.dvl_aft.sigma' ", 0), 0u) << e;
  // Defaulted: the section's line (where `dvl_aft:` is written).
  EXPECT_FALSE(p.given("scale"));
  EXPECT_EQ(p.where("scale"), file + ":3");
  EXPECT_EQ(errorOf([&] { throw p.invalid("scale", "must be positive"); }),
            file + ":3: key 'plugins.dvl_aft.scale' must be positive.");

  // A value from --set names the override.
  ConfigNode over = root;
  applyOverride(over, "plugins.dvl_aft.scale=-2");
  const Params q = validateParams(schema, over.find("plugins")->find("dvl_aft"), "plugins.dvl_aft", "dvl_aft", over);
  e = errorOf([&] { q.positive("scale"); });
  EXPECT_EQ(e, "--set plugins.dvl_aft.scale: key 'plugins.dvl_aft.scale' must be a positive number (got -2).");
  // ... and is a usage error (exit 2) by its type, the plugin's own check as the declared range.
  EXPECT_THROW(q.positive("scale"), UsageError);
  EXPECT_THROW(q.positive("max_speed"), InputError);  // still the file's value

  // The initializer's section has the prefix "init"; a flow map is located at its key too.
  const std::string c2 = write("init.yaml", "init: { type: dvl_imu_init, static_window: 0 }\n");
  const ConfigNode root2 = loadConfigFile(c2);
  ParamSchema s2;
  s2.add("static_window", 2.0, "s", "window").add("min_samples", 4, "", "samples");
  const Params ip = validateParams(s2, root2.find("init"), "init", "init", root2);
  e = errorOf([&] { ip.positive("static_window"); });
  EXPECT_EQ(e, fs::weakly_canonical(c2).string() + ":1: key 'init.static_window' must be a positive number (got 0).");
  e = errorOf([&] { ip.atLeast("min_samples", 5); });
  EXPECT_EQ(e, fs::weakly_canonical(c2).string() + ":1: key 'init.min_samples' must be at least 5 (got 4).");
}

TEST(DidYouMean, FindsCloseWordsOnly) {
  EXPECT_EQ(didYouMean("sigma_pxx", {"sigma_px", "max_clones"}), "sigma_px");
  EXPECT_EQ(didYouMean("completely_else", {"sigma_px", "max_clones"}), "");
}
