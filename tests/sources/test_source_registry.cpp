// The one scheme rule (uriScheme) and the one source registry (openSource): drive letters and
// paths with a ':' are paths, a registered scheme names its kind, an in-process generator is a
// kind like the recording formats, a path that does not exist says so (issue 25 items 5 and 6).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "dvio/error.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/runtime/source.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sources/sources.hpp"

namespace fs = std::filesystem;
using namespace dvio;

namespace {

std::string inputErrorOf(const std::string& uri) {
  try {
    openSource(uri);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(UriScheme, TheOneRule) {
  EXPECT_EQ(uriScheme("synthetic:icewater?seed=1"), "synthetic");
  EXPECT_EQ(uriScheme("euroc:/data/MH_01"), "euroc");
  EXPECT_EQ(uriScheme("bag:run.bag"), "bag");
  EXPECT_EQ(uriScheme("c++:x"), "c++");
  // Drive letters are paths.
  EXPECT_EQ(uriScheme("C:\\data\\run"), "");
  EXPECT_EQ(uriScheme("c:/data/run"), "");
  // A '/', '\\' or '.' before the ':' makes a path, as does an upper-case or digit-led name.
  EXPECT_EQ(uriScheme("runs/a:b"), "");
  EXPECT_EQ(uriScheme("./x:y"), "");
  EXPECT_EQ(uriScheme("log.v2:3"), "");
  EXPECT_EQ(uriScheme("Run:1"), "");
  EXPECT_EQ(uriScheme("2020:1"), "");
  EXPECT_EQ(uriScheme("plain/path.bag"), "");
  EXPECT_EQ(uriScheme(""), "");
}

class SourceRegistry : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sources::registerRecordingSources();
    registerDatasetScheme("synthetic", [](const std::string& what, const std::map<std::string, std::string>& q) {
      Dataset ds;
      ds.meta.name = what + " seed " + q.at("seed");
      ds.imu = {{0.0, Vec3::Zero(), Vec3(0, 0, 9.81)}, {0.01, Vec3::Zero(), Vec3(0, 0, 9.81)}};
      return ds;
    });
  }
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("dvio_registry_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(SourceRegistry, AGeneratorIsASourceKindOfItsScheme) {
  SourcePtr src = openSource("synthetic:icewater?seed=1");
  EXPECT_EQ(src->meta().name, "icewater seed 1");
  EXPECT_EQ(src->uri(), "synthetic:icewater?seed=1");
  EXPECT_EQ(readAll(*src).imu.size(), 2u);
  // A scheme no kind registered lists the known ones (generators and recording formats alike).
  const std::string e = inputErrorOf("nosuch:x");
  EXPECT_NE(e.find("'nosuch:x'"), std::string::npos) << e;
  EXPECT_NE(e.find("synthetic"), std::string::npos) << e;
  EXPECT_NE(e.find("euroc"), std::string::npos) << e;
}

TEST_F(SourceRegistry, PathsThatDoNotExistSaySo) {
  EXPECT_EQ(inputErrorOf("nosuch.bag"), "nosuch.bag: no such file or directory.");
  EXPECT_EQ(inputErrorOf("/no/such/folder"), "/no/such/folder: no such file or directory.");
  EXPECT_EQ(inputErrorOf("runs/a:b"), "runs/a:b: no such file or directory.");
  EXPECT_EQ(inputErrorOf("C:\\data"), "C:\\data: no such file or directory.");
}

TEST_F(SourceRegistry, AnExistingPathGoesToTheKindThatTakesIt) {
  // A folder with a ':' after a '/': a path, opened as a dataset folder.
  const fs::path folder = dir_ / "run:1";
  Dataset ds;
  ds.meta.imu_rate = 100.0;
  ds.imu = {{0.0, Vec3::Zero(), Vec3(0, 0, 9.81)}, {0.01, Vec3::Zero(), Vec3(0, 0, 9.81)}};
  writeDatasetDirectory(ds, folder.string());
  SourcePtr src = openSource(folder.string());
  EXPECT_EQ(src->kind(), "dataset folder");
  EXPECT_EQ(readAll(*src).imu.size(), 2u);
  // A file no kind takes.
  const fs::path text = dir_ / "notes.txt";
  std::ofstream(text) << "hello\n";
  const std::string e = inputErrorOf(text.string());
  EXPECT_NE(e.find(text.string() + ": not a recording dvio reads"), std::string::npos) << e;
  EXPECT_NE(e.find("ROS1 bag"), std::string::npos) << e;
}

}  // namespace
