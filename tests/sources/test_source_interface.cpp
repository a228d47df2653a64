// The kernel's streaming source interface (runtime/source.hpp): the dataset folder read lazily row
// by row with file:line origins and cheap time spans, the bounded IMU window, plugin readers
// (streaming and whole-file) found in a source's folder.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "dvio/error.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/runtime/propagator.hpp"
#include "dvio/runtime/source.hpp"

namespace fs = std::filesystem;
using namespace dvio;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("dvio_srcif_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

Dataset sample() {
  Dataset ds;
  for (int k = 0; k <= 3000; ++k) ds.imu.push_back({k / 100.0, Vec3(1e-3 * k, 0.0, 0.0), Vec3(0.0, 0.0, 9.8)});
  for (int k = 0; k < 40; ++k)
    ds.streams[mtype::kDvl].push_back(std::make_shared<DvlVelocity>(0.25 * k + 0.1, Vec3(0.1 * k, 0.0, 0.0), true));
  for (int k = 0; k < 6; ++k) {
    std::vector<FeatureObservation> obs = {{k, 0.1, 0.2}, {k + 1, 0.3, 0.4}, {k + 2, 0.5, 0.6}};
    ds.streams[mtype::kFeatures].push_back(std::make_shared<FeatureFrame>(k / 10.0, obs));
  }
  return ds;
}

class HeadingLike final : public Measurement {
 public:
  HeadingLike(double t, double v) : Measurement(t, "heading"), v(v) {}
  double v;
};

TEST(SourceInterface, DirectoryStreamsLazilyWithOriginsAndSpans) {
  const fs::path d = scratch("dir");
  writeDatasetDirectory(sample(), d.string());
  SourcePtr src = directorySource(d.string());
  EXPECT_EQ(src->kind(), "dataset folder");
  const auto imu = src->info(kImuStream);
  ASSERT_TRUE(imu);
  EXPECT_EQ(imu->first, 0.0);  // from the first and last rows, without reading the file through
  EXPECT_EQ(imu->last, 30.0);
  const auto dvl = src->info(mtype::kDvl);
  ASSERT_TRUE(dvl);
  EXPECT_EQ(dvl->last, 0.25 * 39 + 0.1);
  EXPECT_FALSE(src->has(mtype::kPressure));

  StreamReaderPtr r = src->openStream(mtype::kFeatures);
  MeasurementPtr f0 = r->next();
  ASSERT_TRUE(f0);
  EXPECT_EQ(static_cast<const FeatureFrame&>(*f0).observations.size(), 3u);
  EXPECT_EQ(r->origin().str(), (d / "features.csv").string() + ":2");  // the frame's first row
  MeasurementPtr f1 = r->next();
  EXPECT_EQ(r->origin().line, 5);
  EXPECT_EQ(f1->t, 0.1);

  ImuReaderPtr ir = src->openImu();
  ImuSample s;
  ASSERT_TRUE(ir->next(s));
  ASSERT_TRUE(ir->next(s));
  EXPECT_EQ(ir->origin().str(), (d / "imu.csv").string() + ":3");

  // Bad rows are reported when read, with file and line.
  std::ofstream(d / "dvl.csv", std::ios::app) << "1.0,0,0,0,1\n";
  StreamReaderPtr bad = src->openStream(mtype::kDvl);
  try {
    while (bad->next()) {
    }
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dvl.csv:42: field 't' must increase"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(SourceInterface, ImuWindowStaysBoundedAndInterpolatesLikeTheWholeRecording) {
  std::vector<ImuSample> all;
  for (int k = 0; k <= 100000; ++k) all.push_back({k / 100.0, Vec3(std::sin(k * 0.01), 0, 0), Vec3::Zero()});
  ImuBuffer buf(vectorImuReader(&all), 10.0);
  size_t peak = 0;
  for (double t = 0.0; t <= 1000.0; t += 0.37) {
    ASSERT_TRUE(buf.covers(t));
    buf.release(t);
    peak = std::max(peak, buf.samples().size());
    size_t c = 0;
    const ImuSample a = ImuPropagator::interpolate(buf.samples(), t, c);
    size_t c2 = 0;
    const ImuSample b = ImuPropagator::interpolate(all, t, c2);
    ASSERT_EQ(a.w, b.w) << t;
  }
  // 10 s of history at 100 Hz, released in batches of at least half the window.
  EXPECT_LT(peak, 2100u);
  EXPECT_GT(buf.base(), 90000u);
  EXPECT_FALSE(buf.covers(1000.5));
  EXPECT_TRUE(buf.exhausted());
}

TEST(SourceInterface, PluginReadersStreamFromTheSourceFolder) {
  const fs::path d = scratch("plugin");
  writeDatasetDirectory(sample(), d.string());
  std::ofstream(d / "heading.csv") << "t,yaw\n0.5,0.1\n0.2,0.3\n";
  SourcePtr src = directorySource(d.string());
  MeasurementReader whole;
  whole.type = "heading";
  whole.file = "heading.csv";
  whole.read = [](const std::string& path, const DatasetMeta&) {
    std::vector<MeasurementPtr> v;
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);
    double t, y;
    char c;
    while (in >> t >> c >> y) v.push_back(std::make_shared<HeadingLike>(t, y));
    return v;
  };
  StreamReaderPtr r = openPluginStream(*src, whole);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->next()->t, 0.2);  // a whole-file reader's result is sorted
  EXPECT_EQ(r->next()->t, 0.5);
  EXPECT_EQ(r->next(), nullptr);

  MeasurementReader streaming = whole;
  int opened = 0;
  streaming.open = [&opened](const std::string& path, const DatasetMeta&) -> StreamReaderPtr {
    ++opened;
    std::vector<MeasurementPtr> v = {std::make_shared<HeadingLike>(1.0, 2.0)};
    Origin o;
    o.file = std::make_shared<const std::string>(path);
    return std::make_unique<VectorStreamReader>(std::move(v), o);
  };
  r = openPluginStream(*src, streaming);
  EXPECT_EQ(opened, 1);
  EXPECT_EQ(r->next()->t, 1.0);

  MeasurementReader missing = whole;
  missing.file = "absent.csv";
  try {
    openPluginStream(*src, missing);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.csv: file not found (needed for measurement type 'heading')"),
              std::string::npos);
  }
  missing.required = false;
  EXPECT_EQ(openPluginStream(*src, missing), nullptr);
  // An in-process source has no folder.
  SourcePtr mem = memorySource(std::make_shared<const Dataset>(sample()));
  missing.required = true;
  EXPECT_THROW(openPluginStream(*mem, missing), InputError);
  fs::remove_all(d);
}

}  // namespace
