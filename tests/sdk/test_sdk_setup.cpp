// Fixture of the SDK end-to-end tests (ctest FIXTURES_SETUP dvio_sdk), one step after the other:
//  1. `cmake --install` this build into work/prefix;
//  2. build the plugin template against that prefix in its own CMake project through
//     find_package(dvio) (`ctest --build-and-test`, warnings as errors) and run its unit tests;
//     then `cmake --install` the template into work/consumer-prefix, and dvio and the template
//     together into work/merged-prefix;
//  3. `dvio sim` (the installed binary) writes a 120 s dataset; heading.csv is added to it: the yaw
//     of the true orientation (groundtruth.tum) at 10 Hz plus N(0, 0.01 rad) noise.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "dvio/math.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "sdk_test_util.hpp"

using namespace sdk_test;

namespace {
constexpr double kHeadingSigma = 0.01;  // rad, as the template's case06_heading.yaml assumes
constexpr int kHeadingDecimation = 10;  // ground truth is 100 Hz: a 10 Hz heading sensor
constexpr double kPi = 3.14159265358979323846;

double wrap(double a) {
  double w = std::remainder(a, 2.0 * kPi);
  return w <= -kPi ? w + 2.0 * kPi : w;
}
}  // namespace

TEST(SdkSetup, InstallBuildTheTemplateAgainstItAndSimulate) {
  const Work w;
  std::error_code ec;
  fs::remove_all(w.root, ec);
  fs::create_directories(w.root);

  // 1. The install.
  const Result inst = run({DVIO_CMAKE_COMMAND, "--install", DVIO_TEST_BUILD_DIR, "--prefix", w.prefix.string()}, "install");
  ASSERT_EQ(inst.status, 0) << inst.describe();
  ASSERT_TRUE(fs::is_regular_file(w.dvio())) << inst.describe();

  // 2. The template, as a user builds it: only the installed package on CMAKE_PREFIX_PATH.
  std::vector<std::string> build = {DVIO_CTEST_COMMAND,
                                    "--build-and-test",
                                    std::string(DVIO_SOURCE_DIR) + "/templates/heading_plugin",
                                    w.template_build.string(),
                                    "--build-generator",
                                    DVIO_CMAKE_GENERATOR,
                                    "--build-noclean",
                                    "--build-options",
                                    "-DCMAKE_PREFIX_PATH=" + w.prefix.string(),
                                    "-DCMAKE_BUILD_TYPE=Release",
                                    "-DCMAKE_CXX_COMPILER=" DVIO_CXX_COMPILER,
                                    "-DCMAKE_COMPILE_WARNING_AS_ERROR=ON",
                                    "-DCMAKE_INSTALL_PREFIX=" + w.consumer_prefix.string()};
  if (std::string(DVIO_CXX_LAUNCHER).size()) build.push_back("-DCMAKE_CXX_COMPILER_LAUNCHER=" DVIO_CXX_LAUNCHER);
  for (const char* a : {"--test-command", DVIO_CTEST_COMMAND, "--output-on-failure"}) build.push_back(a);
  const Result tpl = run(build, "template", {"CMAKE_BUILD_PARALLEL_LEVEL=2"});
  ASSERT_EQ(tpl.status, 0) << tpl.describe();
  EXPECT_NE(tpl.out.find("HeadingModel.JacobianMatchesCentralDifferences"), std::string::npos) << tpl.describe();
  EXPECT_NE(tpl.out.find("100% tests passed"), std::string::npos) << tpl.describe();
  ASSERT_TRUE(fs::is_regular_file(w.template_build / "dvio_heading.so")) << tpl.describe();

  const Result tinst = run({DVIO_CMAKE_COMMAND, "--install", w.template_build.string()}, "template-install");
  ASSERT_EQ(tinst.status, 0) << tinst.describe();
  // A user who installs the plugin next to dvio: both into one prefix.
  const Result m1 =
      run({DVIO_CMAKE_COMMAND, "--install", DVIO_TEST_BUILD_DIR, "--prefix", w.merged_prefix.string()}, "merged-dvio");
  ASSERT_EQ(m1.status, 0) << m1.describe();
  const Result m2 = run({DVIO_CMAKE_COMMAND, "--install", w.template_build.string(), "--prefix", w.merged_prefix.string()},
                        "merged-template");
  ASSERT_EQ(m2.status, 0) << m2.describe();

  // 3. The dataset, written by the installed binary (its scenario comes from share/dvio/configs).
  const Result sim = run({w.dvio().string(), "sim", "--out", w.dataset.string(), "--duration", "120", "--camera",
                          "features", "--quiet"},
                         "sim");
  ASSERT_EQ(sim.status, 0) << sim.describe();
  const auto gt = dvio::readTum((w.dataset / "groundtruth.tum").string());
  ASSERT_GT(gt.size(), 1000u);

  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, kHeadingSigma);
  std::ofstream out(w.dataset / "heading.csv");
  out << "# heading of the IMU x axis in G, rad: yaw(R_ItoG) of groundtruth.tum + N(0, " << kHeadingSigma << ")\n";
  out << "t,yaw\n";
  out.precision(17);
  for (size_t i = 0; i < gt.size(); i += kHeadingDecimation)
    out << gt[i].t << "," << wrap(dvio::yawOf(gt[i].q.toRotationMatrix()) + noise(rng)) << "\n";
  out.close();
  ASSERT_TRUE(out.good());
}
