// The installed SDK from a user's side (after test_sdk_setup, ctest fixture dvio_sdk): the prefix's
// layout and RPATH, what find_package(dvio) gives, `dvio plugins` listing built-in and third-party
// plugins, and case 6 run by the installed dvio with and without the template's heading update.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <regex>
#include <set>

#include "dvio/math.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "dvio/version.hpp"
#include "sdk_test_util.hpp"

using namespace sdk_test;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::set<std::string> filesIn(const fs::path& dir, const std::string& ext) {
  std::set<std::string> s;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && e.path().extension() == ext) s.insert(e.path().filename().string());
  return s;
}

bool under(const fs::path& p, const fs::path& dir) {
  const std::string a = fs::weakly_canonical(p).string(), b = fs::weakly_canonical(dir).string() + "/";
  return a.rfind(b, 0) == 0;
}

/// One row of `dvio plugins`: name, version, roles, parameter count, library (or the error).
struct PluginRow {
  std::string name, version, roles, params, library;
};

std::vector<PluginRow> parsePluginsTable(const std::string& text) {
  std::vector<PluginRow> rows;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::istringstream f(line);
    PluginRow r;
    if (f >> r.name >> r.version >> r.roles >> r.params >> r.library) rows.push_back(r);
  }
  return rows;
}

const PluginRow* findRow(const std::vector<PluginRow>& rows, const std::string& name) {
  for (const auto& r : rows)
    if (r.name == name) return &r;
  return nullptr;
}

/// RMS and max of the yaw error wrap(yaw(est) − yaw(gt)) over the estimate's poses (ground truth at
/// the nearest stamp, within 6 ms).  No alignment: the heading sensor observes yaw in G itself.
struct YawError {
  double rms = 0.0, max = 0.0;
  size_t poses = 0;
};

YawError yawError(const std::vector<dvio::StampedPose>& gt, const std::vector<dvio::StampedPose>& est) {
  YawError e;
  double sum = 0.0;
  for (const auto& p : est) {
    auto it = std::lower_bound(gt.begin(), gt.end(), p.t,
                               [](const dvio::StampedPose& g, double t) { return g.t < t; });
    if (it != gt.begin() && (it == gt.end() || std::abs((it - 1)->t - p.t) < std::abs(it->t - p.t))) --it;
    if (it == gt.end() || std::abs(it->t - p.t) > 0.006) continue;
    double d = std::remainder(dvio::yawOf(p.q.toRotationMatrix()) - dvio::yawOf(it->q.toRotationMatrix()), 2.0 * kPi);
    d = std::abs(d);
    sum += d * d;
    e.max = std::max(e.max, d);
    ++e.poses;
  }
  if (e.poses) e.rms = std::sqrt(sum / static_cast<double>(e.poses));
  return e;
}

/// "  heading.accepted              : 1180" in the run summary.
double reported(const std::string& out, const std::string& key) {
  std::smatch m;
  const std::regex re("\\n\\s*" + std::regex_replace(key, std::regex("\\."), "\\.") + "\\s*:\\s*([-+0-9.eE]+)");
  if (!std::regex_search(out, m, re)) return NAN;
  return std::stod(m[1]);
}

}  // namespace

// ---------------------------------------------------------------------------------- the prefix
TEST(SdkInstalledLayout, HoldsBinaryLibrarySdkHeadersPluginsConfigsAndPackage) {
  const Work w;
  const fs::path lib = w.prefix / DVIO_INSTALL_LIBDIR;
  EXPECT_TRUE(fs::is_regular_file(w.dvio()));
  EXPECT_TRUE(fs::exists(lib / "libdvio_core.so"));
  // The soname carries the major version (core/CMakeLists.txt SOVERSION).
  EXPECT_TRUE(fs::exists(lib / ("libdvio_core.so." DVIO_SOVERSION)));
  EXPECT_TRUE(fs::is_regular_file(lib / ("libdvio_core.so." DVIO_PROJECT_VERSION)));
  for (const char* f : {"dvioConfig.cmake", "dvioConfigVersion.cmake", "dvioTargets.cmake", "DvioPlugin.cmake"})
    EXPECT_TRUE(fs::is_regular_file(lib / "cmake" / "dvio" / f)) << f;

  // The SDK headers are exactly core/include/dvio; the runtime headers exactly those a host needs.
  EXPECT_EQ(filesIn(w.prefix / "include" / "dvio", ".hpp"), filesIn(fs::path(DVIO_SOURCE_DIR) / "core/include/dvio", ".hpp"));
  EXPECT_EQ(filesIn(w.prefix / "include" / "dvio" / "runtime", ".hpp"),
            filesIn(fs::path(DVIO_SOURCE_DIR) / "core/runtime/include/dvio/runtime", ".hpp"));
  EXPECT_FALSE(fs::exists(w.prefix / "include" / "dvio" / "sim"));
  EXPECT_FALSE(fs::exists(w.prefix / "include" / "dvio" / "eval"));
  std::set<std::string> dirs;
  for (const auto& e : fs::directory_iterator(w.prefix / "include" / "dvio"))
    if (e.is_directory()) dirs.insert(e.path().filename().string());
  EXPECT_EQ(dirs, (std::set<std::string>{"runtime", "testing"}));
  // The SDK's test tools (dvio/testing/) are installed with it.
  EXPECT_EQ(filesIn(w.prefix / "include" / "dvio" / "testing", ".hpp"),
            filesIn(fs::path(DVIO_SOURCE_DIR) / "core/include/dvio/testing", ".hpp"));
  EXPECT_TRUE(fs::is_regular_file(w.prefix / "include" / "dvio" / "testing" / "test_kernel.hpp"));

  // Every plugin the build made, and nothing else (the loader tests' plugins stay in the build tree).
  EXPECT_EQ(filesIn(w.pluginDir(), ".so"), filesIn(fs::path(DVIO_TEST_BUILD_DIR) / "plugins", ".so"));
  for (const char* p : {"dvio_dvl_velocity.so", "dvio_pressure.so", "dvio_dvl_imu_init.so"})
    EXPECT_TRUE(fs::is_regular_file(w.pluginDir() / p)) << p;
  EXPECT_FALSE(fs::exists(w.pluginDir() / "dvio_testsensor.so"));

  EXPECT_EQ(filesIn(w.prefix / "share" / "dvio" / "configs", ".yaml"),
            filesIn(fs::path(DVIO_SOURCE_DIR) / "configs", ".yaml"));
  EXPECT_TRUE(fs::is_regular_file(w.prefix / "share" / "dvio" / "configs" / "scenarios" / "icewater.yaml"));
}

TEST(SdkInstalledLayout, BinaryFindsTheInstalledLibraryThroughItsRunpath) {
  const Work w;
  const Result elf = run({"readelf", "-d", w.dvio().string()}, "readelf");
  ASSERT_EQ(elf.status, 0) << elf.describe();
  EXPECT_NE(elf.out.find("[$ORIGIN/../" DVIO_INSTALL_LIBDIR "]"), std::string::npos) << elf.describe();

  const Result ldd = run({"ldd", w.dvio().string()}, "ldd");
  ASSERT_EQ(ldd.status, 0) << ldd.describe();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(ldd.out, m, std::regex("libdvio_core\\.so\\." DVIO_SOVERSION " => (\\S+)"))) << ldd.describe();
  EXPECT_TRUE(fs::equivalent(fs::path(m[1].str()), w.prefix / DVIO_INSTALL_LIBDIR / ("libdvio_core.so." DVIO_SOVERSION))) << ldd.out;
}

// ---------------------------------------------------------------------------------- the package
TEST(SdkPackage, GivesTheSdkTargetRefusesAnotherMajorAndServesAHost) {
  const Work w;
  const fs::path build = w.root / "probe-build";
  const std::string major = std::to_string(DVIO_VERSION_MAJOR + 1) + ".0";
  std::vector<std::string> cfg = {DVIO_CMAKE_COMMAND,
                                  "-S",
                                  std::string(DVIO_SOURCE_DIR) + "/tests/sdk/package_probe",
                                  "-B",
                                  build.string(),
                                  "-G",
                                  DVIO_CMAKE_GENERATOR,
                                  "-DCMAKE_PREFIX_PATH=" + w.prefix.string(),
                                  "-DCMAKE_CXX_COMPILER=" DVIO_CXX_COMPILER,
                                  "-DCMAKE_BUILD_TYPE=Release",
                                  "-DCMAKE_COMPILE_WARNING_AS_ERROR=ON",
                                  "-DPROBE_VERSION=" DVIO_PROJECT_VERSION,
                                  "-DPROBE_OTHER_MAJOR=" + major};
  if (std::string(DVIO_CXX_LAUNCHER).size()) cfg.push_back("-DCMAKE_CXX_COMPILER_LAUNCHER=" DVIO_CXX_LAUNCHER);
  const Result c = run(cfg, "probe-configure");
  ASSERT_EQ(c.status, 0) << c.describe();
  EXPECT_NE(c.out.find("probe: other_major_found=0"), std::string::npos) << c.describe();
  EXPECT_NE(c.out.find("probe: version=" DVIO_PROJECT_VERSION "\n"), std::string::npos) << c.describe();
  EXPECT_NE(c.out.find("probe: abi=" + std::to_string(DVIO_SDK_ABI_MAJOR) + "\n"), std::string::npos) << c.describe();
  EXPECT_NE(c.out.find("probe: sdk.INTERFACE_INCLUDE_DIRECTORIES=" + (w.prefix / "include").string() + "\n"),
            std::string::npos)
      << c.describe();
  EXPECT_NE(c.out.find("probe: sdk.INTERFACE_COMPILE_DEFINITIONS=BOOST_DLL_USE_STD_FS\n"), std::string::npos)
      << c.describe();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(c.out, m, std::regex("probe: sdk.INTERFACE_LINK_LIBRARIES=([^\\n]*)"))) << c.out;
  std::set<std::string> links;
  std::istringstream ls(m[1].str());
  for (std::string item; std::getline(ls, item, ';');) links.insert(item);
  EXPECT_EQ(links, (std::set<std::string>{"Eigen3::Eigen", "Boost::headers", "opencv_core", "dl"})) << m[1];
  EXPECT_NE(c.out.find("probe: dvio_add_plugin=defined"), std::string::npos) << c.describe();

  const Result b = run({DVIO_CMAKE_COMMAND, "--build", build.string()}, "probe-build", {"CMAKE_BUILD_PARALLEL_LEVEL=2"});
  ASSERT_EQ(b.status, 0) << b.describe();
  const Result h = run({(build / "probe_host").string()}, "probe-host");
  ASSERT_EQ(h.status, 0) << h.describe();
  EXPECT_NE(h.out.find("plugin dvl_velocity 1.0.0 " + (w.pluginDir() / "dvio_dvl_velocity.so").string()),
            std::string::npos)
      << h.describe();
  EXPECT_EQ(h.out.find(std::string(DVIO_TEST_BUILD_DIR) + "/plugins\n"), std::string::npos) << h.describe();
}

// ---------------------------------------------------------------------------------- dvio plugins
TEST(SdkPlugins, InstalledDvioListsItsInstalledPluginsWithNoEnvironment) {
  const Work w;
  const Result r = run({w.dvio().string(), "plugins"}, "plugins-installed");
  ASSERT_EQ(r.status, 0) << r.describe();
  const auto rows = parsePluginsTable(r.out);
  const auto expected = filesIn(w.pluginDir(), ".so");
  ASSERT_EQ(rows.size(), expected.size()) << r.describe();
  for (const auto& row : rows) {
    EXPECT_TRUE(expected.count("dvio_" + row.name + ".so")) << row.name;
    EXPECT_TRUE(under(row.library, w.pluginDir())) << row.name << " from " << row.library;
    EXPECT_NE(row.roles, "(not");
    EXPECT_TRUE(std::regex_match(row.version, std::regex("[0-9]+\\.[0-9]+\\.[0-9]+"))) << row.version;
    EXPECT_GT(std::stoi(row.params), 0) << row.name;
  }
  ASSERT_NE(findRow(rows, "dvl_velocity"), nullptr) << r.out;
  EXPECT_EQ(findRow(rows, "dvl_velocity")->roles, "sensor-update");
  ASSERT_NE(findRow(rows, "dvl_imu_init"), nullptr) << r.out;
  EXPECT_EQ(findRow(rows, "dvl_imu_init")->roles, "initializer");
  EXPECT_EQ(r.out.find(std::string(DVIO_TEST_BUILD_DIR) + "/plugins/"), std::string::npos) << r.out;
}

TEST(SdkPlugins, ListsTheThirdPartyPluginWithRoleVersionAndParameters) {
  const Work w;
  const Result r =
      run({w.dvio().string(), "plugins"}, "plugins-third-party", {"DVIO_PLUGIN_PATH=" + w.template_build.string()});
  ASSERT_EQ(r.status, 0) << r.describe();
  const auto rows = parsePluginsTable(r.out);
  const PluginRow* h = findRow(rows, "heading");
  ASSERT_NE(h, nullptr) << r.describe();
  EXPECT_EQ(h->version, "1.0.0");
  EXPECT_EQ(h->roles, "sensor-update");
  EXPECT_EQ(h->params, "7");
  EXPECT_TRUE(fs::equivalent(h->library, w.template_build / "dvio_heading.so")) << h->library;
  const PluginRow* p = findRow(rows, "pressure");
  ASSERT_NE(p, nullptr) << r.out;
  EXPECT_TRUE(under(p->library, w.pluginDir())) << p->library;

  // The template's own install (the consumer's lib/dvio/plugins), through --plugin-path.
  const fs::path consumer = w.consumer_prefix / DVIO_INSTALL_LIBDIR / "dvio" / "plugins";
  const Result d = run({w.dvio().string(), "plugins", "--plugin-path", consumer.string(), "--describe", "heading"},
                       "plugins-describe");
  ASSERT_EQ(d.status, 0) << d.describe();
  EXPECT_NE(d.out.find("heading 1.0.0"), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("roles: sensor-update"), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("library: " + (consumer / "dvio_heading.so").string()), std::string::npos) << d.out;
  EXPECT_TRUE(std::regex_search(d.out, std::regex("\\n\\s+sigma\\s+double\\s+0\\.01\\s+rad\\s+\\[1e-06, 3\\.2\\]\\s+yaw noise"))) << d.out;
  for (const char* key : {"yaw_offset", "time_offset", "gate", "chi2_percentile", "chi2_multiplier", "required"})
    EXPECT_TRUE(std::regex_search(d.out, std::regex(std::string("\\n\\s+") + key + "\\s"))) << key << "\n" << d.out;
}

TEST(SdkPlugins, ThirdPartyPluginInstalledNextToDvioIsFoundWithNoPath) {
  const Work w;
  const fs::path merged = w.merged_prefix / DVIO_INSTALL_LIBDIR / "dvio" / "plugins";
  const Result r = run({(w.merged_prefix / "bin" / "dvio").string(), "plugins"}, "plugins-merged");
  ASSERT_EQ(r.status, 0) << r.describe();
  const auto rows = parsePluginsTable(r.out);
  EXPECT_EQ(rows.size(), filesIn(w.pluginDir(), ".so").size() + 1) << r.out;
  const PluginRow* h = findRow(rows, "heading");
  ASSERT_NE(h, nullptr) << r.out;
  EXPECT_EQ(h->roles, "sensor-update");
  EXPECT_TRUE(fs::equivalent(h->library, merged / "dvio_heading.so")) << h->library;
  for (const auto& row : rows) EXPECT_TRUE(under(row.library, merged)) << row.name << " from " << row.library;
}

// ---------------------------------------------------------------------------------- the heading update
TEST(SdkHeading, TemplatePluginLowersTheYawErrorOfCase6) {
  const Work w;
  const std::string case6 = std::string(DVIO_SOURCE_DIR) + "/configs/case06.yaml";
  const std::string with_heading = std::string(DVIO_SOURCE_DIR) + "/templates/heading_plugin/case06_heading.yaml";
  const fs::path est_without = w.root / "case06.tum", est_with = w.root / "case06_heading.tum";
  const fs::path cov_without = w.root / "case06.cov.csv", cov_with = w.root / "case06_heading.cov.csv";

  const Result a = run({w.dvio().string(), "run", case6, "--data", w.dataset.string(), "--out", est_without.string(),
                        "--cov", cov_without.string(), "--quiet", "--no-eval"},
                       "run-case06");
  ASSERT_EQ(a.status, 0) << a.describe();
  // The example config's plugin_path names the template's in-source build folder; here the template
  // was built elsewhere, so the list is replaced on the command line.
  const Result b = run({w.dvio().string(), "run", with_heading, "--data", w.dataset.string(), "--out",
                        est_with.string(), "--cov", cov_with.string(), "--quiet", "--no-eval", "--set",
                        "plugin_path=[" + w.template_build.string() + "]"},
                       "run-case06-heading");
  ASSERT_EQ(b.status, 0) << b.describe();

  const auto gt = dvio::readTum((w.dataset / "groundtruth.tum").string());
  const YawError e0 = yawError(gt, dvio::readTum(est_without.string()));
  const YawError e1 = yawError(gt, dvio::readTum(est_with.string()));
  ASSERT_GT(e0.poses, 1000u);
  ASSERT_GT(e1.poses, 1000u);
  RecordProperty("yaw_rms_without_deg", std::to_string(e0.rms * 180.0 / kPi));
  RecordProperty("yaw_rms_with_deg", std::to_string(e1.rms * 180.0 / kPi));
  std::cout << "yaw error RMS / max: case 6 " << e0.rms * 180.0 / kPi << " / " << e0.max * 180.0 / kPi
            << " deg, with heading " << e1.rms * 180.0 / kPi << " / " << e1.max * 180.0 / kPi << " deg\n";
  EXPECT_LT(e1.rms, 0.5 * e0.rms) << b.out;
  EXPECT_LT(e1.max, e0.max) << b.out;
  // The filter knows it: the final variance of the orientation error about the IMU z axis (about
  // the yaw for a near-level vehicle) stays below the sensor's sigma² with the heading, and grows
  // above it without (yaw is unobservable from IMU, DVL and pressure).
  const auto c0 = dvio::readCovarianceCsv(cov_without.string()), c1 = dvio::readCovarianceCsv(cov_with.string());
  ASSERT_FALSE(c0.empty());
  ASSERT_FALSE(c1.empty());
  EXPECT_LT(c1.back().P_rot(2, 2), 0.01 * 0.01) << c1.back().P_rot;
  EXPECT_LT(c1.back().P_rot(2, 2), c0.back().P_rot(2, 2)) << c0.back().P_rot << "\n" << c1.back().P_rot;

  // The heading stream was read and used: 10 Hz over the run after initialization, nearly all accepted.
  const double received = reported(b.out, "heading.received"), accepted = reported(b.out, "heading.accepted");
  EXPECT_GT(received, 1000.0) << b.out;
  EXPECT_GT(accepted, 0.9 * received) << b.out;  // a 95 % gate rejects about 5 %
  EXPECT_LT(reported(b.out, "heading.rms_residual_rad"), 3.0 * 0.01) << b.out;
  EXPECT_TRUE(std::isnan(reported(a.out, "heading.received"))) << a.out;
}

TEST(SdkHeading, BadHeadingFileIsOneSentenceNamingFileLineAndField) {
  const Work w;
  const fs::path bad = w.root / "dataset-bad-heading";
  std::error_code ec;
  fs::remove_all(bad, ec);
  fs::create_directories(bad);
  for (const auto& e : fs::directory_iterator(w.dataset))
    if (e.path().filename() != "heading.csv") fs::create_symlink(e.path(), bad / e.path().filename());
  std::ofstream(bad / "heading.csv") << "t,yaw\n0.0,0.0\n0.1,0.01\n0.2,north\n";

  const std::string cfg = std::string(DVIO_SOURCE_DIR) + "/templates/heading_plugin/case06_heading.yaml";
  const Result r = run({w.dvio().string(), "run", cfg, "--data", bad.string(), "--out", (bad / "est.tum").string(),
                        "--cov", (bad / "est.cov.csv").string(), "--quiet", "--no-eval", "--set",
                        "plugin_path=[" + w.template_build.string() + "]"},
                       "run-bad-heading");
  EXPECT_EQ(r.status, 1) << r.describe();
  EXPECT_NE(r.err.find((bad / "heading.csv").string() + ":4: field 'yaw' is not a number: 'north'."), std::string::npos)
      << r.describe();
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.describe();
}
