// Dataset directory format (PRODUCT.md §5): write -> read round trips every field, and malformed
// files are rejected with the file, line and field or key.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/core.hpp>

#include <fmt/format.h>

#include "dvio/camera_frame.hpp"
#include "dvio/csv.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sources/sources.hpp"
#include "sim_test_util.hpp"

namespace dvio {
namespace {

namespace fs = std::filesystem;
const double kNan = std::numeric_limits<double>::quiet_NaN();

DatasetMeta sampleMeta() {
  DatasetMeta m;
  m.name = "round \"trip\" test";
  m.imu_rate = 200.0;
  m.dvl_rate = 5.0;
  m.pressure_rate = 1.0;
  m.camera_rate = 20.0;
  m.imu_T_dvl.p = Vec3(0.1, -0.2, 0.3);
  m.imu_T_dvl.q = Quat(rotationFromRpy(0.1, 0.2, 0.3));
  m.imu_T_cam.p = Vec3(0.01, 0.02, 1.0 / 3.0);
  m.imu_T_cam.q = Quat(rotationFromRpy(-0.1, 0.0, -1.5707963267948966));
  m.dvl_T_pressure.p = Vec3(0.0, 0.05, -0.05);
  m.camera.width = 640;
  m.camera.height = 480;
  m.camera.fx = 401.25;
  m.camera.fy = 402.5;
  m.camera.cx = 319.5;
  m.camera.cy = 239.5;
  m.camera.dist = {-0.05, 0.01, 5e-4, -3e-4};
  m.dvl.beam_angle_deg = 30.0;
  for (size_t i = 0; i < 4; ++i) m.dvl.beam_dirs[i] = Vec3(0.1 * i, 0.2, 1.0).normalized();
  m.water_density = 1025.0;
  m.gravity = 9.81;
  m.atmosphere_pa = 100000.0;
  m.imu_noise.gyro_noise = 1.6968e-4;
  m.imu_noise.accel_walk = 3.0e-3;
  m.dvl_velocity_sigma = 0.1;
  m.dvl_range_sigma = 0.03;
  m.pressure_sigma = 50.0;
  m.pixel_sigma = 0.7;
  m.time_offset_dvl = -10.0;
  m.time_offset_camera = 0.0125;
  m.time_offset_pressure = 1e-3;
  m.extra["sim.seed"] = "7";
  m.extra["note"] = "a: b, \"c\"";
  return m;
}

void expectSameMeta(const DatasetMeta& a, const DatasetMeta& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.imu_rate, b.imu_rate);
  EXPECT_EQ(a.dvl_rate, b.dvl_rate);
  EXPECT_EQ(a.pressure_rate, b.pressure_rate);
  EXPECT_EQ(a.camera_rate, b.camera_rate);
  for (const auto& [x, y] : {std::pair{&a.imu_T_dvl, &b.imu_T_dvl}, std::pair{&a.imu_T_cam, &b.imu_T_cam},
                             std::pair{&a.dvl_T_pressure, &b.dvl_T_pressure}}) {
    EXPECT_EQ(x->p, y->p);
    EXPECT_LT(x->q.angularDistance(y->q), 1e-15);
  }
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  EXPECT_EQ(a.camera.fx, b.camera.fx);
  EXPECT_EQ(a.camera.fy, b.camera.fy);
  EXPECT_EQ(a.camera.cx, b.camera.cx);
  EXPECT_EQ(a.camera.cy, b.camera.cy);
  EXPECT_EQ(a.camera.dist, b.camera.dist);
  EXPECT_EQ(a.dvl.beam_angle_deg, b.dvl.beam_angle_deg);
  for (size_t i = 0; i < 4; ++i) EXPECT_LT((a.dvl.beam_dirs[i] - b.dvl.beam_dirs[i]).norm(), 1e-15);
  EXPECT_EQ(a.water_density, b.water_density);
  EXPECT_EQ(a.gravity, b.gravity);
  EXPECT_EQ(a.atmosphere_pa, b.atmosphere_pa);
  EXPECT_EQ(a.imu_noise.gyro_noise, b.imu_noise.gyro_noise);
  EXPECT_EQ(a.imu_noise.accel_noise, b.imu_noise.accel_noise);
  EXPECT_EQ(a.imu_noise.gyro_walk, b.imu_noise.gyro_walk);
  EXPECT_EQ(a.imu_noise.accel_walk, b.imu_noise.accel_walk);
  EXPECT_EQ(a.dvl_velocity_sigma, b.dvl_velocity_sigma);
  EXPECT_EQ(a.dvl_range_sigma, b.dvl_range_sigma);
  EXPECT_EQ(a.pressure_sigma, b.pressure_sigma);
  EXPECT_EQ(a.pixel_sigma, b.pixel_sigma);
  EXPECT_EQ(a.time_offset_dvl, b.time_offset_dvl);
  EXPECT_EQ(a.time_offset_camera, b.time_offset_camera);
  EXPECT_EQ(a.time_offset_pressure, b.time_offset_pressure);
  EXPECT_EQ(a.extra, b.extra);
}

cv::Mat testImage(int k) {
  cv::Mat m(48, 64, CV_8UC1);
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) m.at<unsigned char>(r, c) = static_cast<unsigned char>((r * 7 + c * 3 + k * 11) % 256);
  return m;
}

Dataset sampleDataset() {
  Dataset ds;
  ds.meta = sampleMeta();
  for (int k = 0; k < 50; ++k) {
    const double t = k / 200.0;
    ds.imu.push_back({t, Vec3(1e-3 * k, -0.1 / 3.0, 2e-7), Vec3(0.1, 0.2 * k, 9.80733 + 1.0 / 7.0)});
    ds.groundtruth.push_back({t, Vec3(0.5 * t, -t, 0.25), Quat(rotationFromRpy(0.0, 0.1 * t, t))});
  }
  auto& dvl = ds.streams[mtype::kDvl];
  auto& beams = ds.streams[mtype::kDvlBeams];
  for (int k = 0; k < 6; ++k) {
    const bool valid = k != 3;
    const Vec3 v = valid ? Vec3(0.4, -0.01 * k, 1.0 / 3.0) : Vec3::Constant(kNan);
    dvl.push_back(std::make_shared<DvlVelocity>(0.2 * k, v, valid));
    beams.push_back(std::make_shared<DvlBeamRanges>(0.2 * k, std::array<double, 4>{1.5, k == 2 ? kNan : 1.6, 2.0 / 3.0, 1.8}));
  }
  ds.streams[mtype::kPressure].push_back(std::make_shared<PressureReading>(0.0, 140542.123456789));
  ds.streams[mtype::kPressure].push_back(std::make_shared<PressureReading>(0.5, 140500.5));
  for (int k = 0; k < 3; ++k) {
    std::vector<FeatureObservation> obs = {{10, 0.1 * k, -0.2}, {11 + k, 1.0 / 3.0, 0.25}};
    ds.streams[mtype::kFeatures].push_back(std::make_shared<FeatureFrame>(0.05 * k, obs));
  }
  for (int k = 0; k < 3; ++k)
    ds.streams[mtype::kCamera].push_back(std::make_shared<CameraFrame>(
        0.05 * k, fmt::format("images/{:06d}.png", k), [k]() { return testImage(k); }));
  return ds;
}

TEST(DatasetIo, MetaRoundTripIsExact) {
  const std::string dir = simtest::freshDir("meta_rt");
  const DatasetMeta m = sampleMeta();
  writeMeta(dir + "/meta.yaml", m);
  expectSameMeta(m, readMeta(dir + "/meta.yaml"));
  // The lens model goes through meta.yaml too (camera.model).
  DatasetMeta fisheye = m;
  fisheye.camera.model = DistortionModel::Equidistant;
  writeMeta(dir + "/meta.yaml", fisheye);
  EXPECT_EQ(readMeta(dir + "/meta.yaml").camera.model, DistortionModel::Equidistant);
  EXPECT_EQ(m.camera.model, DistortionModel::Radtan);
  EXPECT_EQ(readMeta(dir + "/meta.yaml").camera.dist, m.camera.dist);
}

TEST(DatasetIo, DirectoryRoundTripKeepsEveryField) {
  const std::string dir = simtest::freshDir("dir_rt");
  const Dataset a = sampleDataset();
  DatasetWriteOptions o;
  o.write_images = true;
  o.jobs = 2;
  writeDatasetDirectory(a, dir, o);
  const Dataset b = readDatasetDirectory(dir);
  EXPECT_EQ(b.directory, dir);
  expectSameMeta(a.meta, b.meta);
  ASSERT_EQ(a.imu.size(), b.imu.size());
  for (size_t i = 0; i < a.imu.size(); ++i) {
    EXPECT_EQ(a.imu[i].t, b.imu[i].t);
    EXPECT_EQ(a.imu[i].w, b.imu[i].w);  // shortest round-trip formatting: bit-exact
    EXPECT_EQ(a.imu[i].a, b.imu[i].a);
  }
  ASSERT_EQ(a.groundtruth.size(), b.groundtruth.size());
  for (size_t i = 0; i < a.groundtruth.size(); ++i) {
    EXPECT_NEAR(a.groundtruth[i].t, b.groundtruth[i].t, 1e-6);
    EXPECT_LT((a.groundtruth[i].p - b.groundtruth[i].p).norm(), 1e-6);
    EXPECT_LT(a.groundtruth[i].q.angularDistance(b.groundtruth[i].q), 1e-8);
  }
  const auto& dv = b.streams.at(mtype::kDvl);
  ASSERT_EQ(dv.size(), 6u);
  for (size_t i = 0; i < 6; ++i) {
    const auto& x = static_cast<const DvlVelocity&>(*a.streams.at(mtype::kDvl)[i]);
    const auto& y = static_cast<const DvlVelocity&>(*dv[i]);
    EXPECT_EQ(x.t, y.t);
    EXPECT_EQ(x.valid, y.valid);
    if (x.valid) {
      EXPECT_EQ(x.v, y.v);
    } else {
      EXPECT_TRUE(y.v.array().isNaN().all());
    }
    const auto& rx = static_cast<const DvlBeamRanges&>(*a.streams.at(mtype::kDvlBeams)[i]);
    const auto& ry = static_cast<const DvlBeamRanges&>(*b.streams.at(mtype::kDvlBeams)[i]);
    for (int j = 0; j < 4; ++j) {
      EXPECT_EQ(rx.hasReturn(j), ry.hasReturn(j));
      if (rx.hasReturn(j)) {
        EXPECT_EQ(rx.range[static_cast<size_t>(j)], ry.range[static_cast<size_t>(j)]);
      }
    }
  }
  EXPECT_EQ(static_cast<const PressureReading&>(*b.streams.at(mtype::kPressure)[0]).pascal, 140542.123456789);
  const auto& ff = b.streams.at(mtype::kFeatures);
  ASSERT_EQ(ff.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    const auto& x = static_cast<const FeatureFrame&>(*a.streams.at(mtype::kFeatures)[k]);
    const auto& y = static_cast<const FeatureFrame&>(*ff[k]);
    EXPECT_EQ(x.t, y.t);
    ASSERT_EQ(x.observations.size(), y.observations.size());
    for (size_t i = 0; i < x.observations.size(); ++i) {
      EXPECT_EQ(x.observations[i].id, y.observations[i].id);
      EXPECT_EQ(x.observations[i].u, y.observations[i].u);
      EXPECT_EQ(x.observations[i].v, y.observations[i].v);
    }
  }
  // Images: written as PNG (lossless), read back lazily from the relative path.
  const auto& cams = b.streams.at(mtype::kCamera);
  ASSERT_EQ(cams.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    const auto& f = static_cast<const CameraFrame&>(*cams[k]);
    EXPECT_EQ(f.path, fmt::format("images/{:06d}.png", k));
    const cv::Mat img = f.image();
    ASSERT_FALSE(img.empty());
    EXPECT_EQ(cv::norm(img, testImage(static_cast<int>(k)), cv::NORM_INF), 0.0);
  }
  // Writing the read dataset again reproduces the files byte for byte (images aside).
  const std::string dir2 = simtest::freshDir("dir_rt2");
  writeDatasetDirectory(b, dir2);
  for (const char* f : {"meta.yaml", "imu.csv", "dvl.csv", "dvl_beams.csv", "pressure.csv", "features.csv", "camera.csv"})
    EXPECT_EQ(simtest::readBytes(dir + "/" + f), simtest::readBytes(dir2 + "/" + f)) << f;
}

TEST(DatasetIo, RewritingAFolderRemovesStaleStandardFiles) {
  const std::string dir = simtest::freshDir("stale");
  writeDatasetDirectory(sampleDataset(), dir);
  ASSERT_TRUE(fs::exists(dir + "/camera.csv"));
  Dataset b = sampleDataset();
  b.streams.erase(mtype::kCamera);
  b.streams.erase(mtype::kDvlBeams);
  b.groundtruth.clear();
  writeDatasetDirectory(b, dir);
  EXPECT_FALSE(fs::exists(dir + "/camera.csv"));
  EXPECT_FALSE(fs::exists(dir + "/dvl_beams.csv"));
  EXPECT_FALSE(fs::exists(dir + "/groundtruth.tum"));
  EXPECT_TRUE(fs::exists(dir + "/features.csv"));
  const Dataset r = readDatasetDirectory(dir);
  EXPECT_EQ(r.streams.count(mtype::kCamera), 0u);
  EXPECT_TRUE(r.groundtruth.empty());
}

TEST(DatasetIo, PluginReadersAddStreams) {
  const std::string dir = simtest::freshDir("plugin_reader");
  writeDatasetDirectory(sampleDataset(), dir);
  simtest::writeText(dir + "/heading.csv", "t,yaw\n0.5,0.1\n0.1,0.2\n");
  MeasurementReader rd;
  rd.type = "heading";
  rd.file = "heading.csv";
  rd.read = [](const std::string& path, const DatasetMeta& meta) {
    EXPECT_EQ(meta.imu_rate, 200.0);
    CsvReader r(path, {"t", "yaw"});
    std::vector<MeasurementPtr> out;
    std::vector<double> v;
    while (r.next(v)) out.push_back(std::make_shared<PressureReading>(v[0], v[1]));
    return out;
  };
  const Dataset ds = readDatasetDirectory(dir, {rd});
  ASSERT_EQ(ds.streams.at("heading").size(), 2u);
  EXPECT_EQ(ds.streams.at("heading")[0]->t, 0.1);  // time-sorted
  MeasurementReader missing = rd;
  missing.file = "absent.csv";
  simtest::expectInputError([&] { readDatasetDirectory(dir, {missing}); }, {"absent.csv", "not found", "heading"});
  missing.required = false;
  EXPECT_TRUE(readDatasetDirectory(dir, {missing}).streams.at("heading").empty());
}

/// A valid dataset folder, then `file` replaced by `text`.
std::string corrupted(const std::string& name, const std::string& file, const std::string& text) {
  const std::string dir = simtest::freshDir("bad_" + name);
  writeDatasetDirectory(sampleDataset(), dir);
  simtest::writeText(dir + "/" + file, text);
  return dir;
}

TEST(DatasetIo, MalformedCsvNamesFileLineAndField) {
  {
    const std::string d = corrupted("imu_num", "imu.csv", "t,wx,wy,wz,ax,ay,az\n0,0,0,0,0,0,9.8\n0.01,0,zz,0,0,0,9.8\n");
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"imu.csv:3:", "field 'wy'", "zz"});
  }
  {
    const std::string d = corrupted("imu_hdr", "imu.csv", "# comment\nt,wx,wy,wz,ax,ay\n");
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"imu.csv:2:", "'az'"});
  }
  {
    const std::string d = corrupted("imu_short", "imu.csv", "t,wx,wy,wz,ax,ay,az\n0,0,0,0,0,0\n");
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"imu.csv:2:", "7 fields"});
  }
  {
    const std::string d = corrupted("imu_time", "imu.csv", "t,wx,wy,wz,ax,ay,az\n0.02,0,0,0,0,0,9.8\n0.01,0,0,0,0,0,9.8\n");
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"imu.csv:3:", "field 't'", "increase"});
  }
  {
    const std::string d = corrupted("imu_nan", "imu.csv", "t,wx,wy,wz,ax,ay,az\n0.02,0,0,nan,0,0,9.8\n");
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"imu.csv:2:", "field 'wz'", "finite"});
  }
  {
    const std::string d = corrupted("dvl_valid", "dvl.csv", "t,vx,vy,vz,valid\n0,0.1,0,0,1\n0.25,0.1,0,0,2\n");
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"dvl.csv:3:", "field 'valid'", "0 or 1"});
  }
  {
    const std::string d = corrupted("beams", "dvl_beams.csv", "t,r1,r2,r3,r4\n0,1.5,-1,,nan\n");
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"dvl_beams.csv:2:", "field 'r2'"});
  }
  {
    const std::string d = corrupted("feat", "features.csv", "t,id,u,v\n0,1,0.1,0.2\n0,1.5,0.1,0.2\n");
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"features.csv:3:", "field 'id'"});
  }
  {
    const std::string d = corrupted("cam", "camera.csv", "t,file\n0,a.png\n0.1,\n");
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"camera.csv:3:", "field 'file'"});
  }
  {
    const std::string d = simtest::freshDir("no_imu");
    writeMeta(d + "/meta.yaml", sampleMeta());
    simtest::expectInputError([&] { readDatasetDirectory(d); }, {"imu.csv", "cannot open"});
  }
  simtest::expectInputError([] { readDatasetDirectory("/nonexistent/dataset"); }, {"/nonexistent/dataset"});
}

TEST(DatasetIo, MalformedMetaNamesFileLineAndKey) {
  auto meta = [](const std::string& name, const std::string& text) {
    const std::string d = simtest::freshDir("meta_" + name);
    simtest::writeText(d + "/meta.yaml", text);
    return d + "/meta.yaml";
  };
  const std::string ok =
      "rates: {imu: 100}\nextrinsics:\n  imu_T_dvl: {p: [0, 0, 0], q: [0, 0, 0, 1]}\n"
      "  imu_T_cam: {p: [0, 0, 0], q: [0, 0, 0, 1]}\n  dvl_T_pressure: {p: [0, 0, 0], q: [0, 0, 0, 1]}\n";
  EXPECT_NO_THROW(readMeta(meta("ok", ok)));
  {
    const std::string f = meta("unknown", ok + "camera:\n  fx: 400\n  fz: 3\n");
    simtest::expectInputError([&] { readMeta(f); }, {"meta.yaml:8: unknown key 'camera.fz'"});
  }
  {
    // camera.model: the two names; a misspelled one is an error naming the line and the choices.
    EXPECT_EQ(readMeta(meta("equidistant", ok + "camera:\n  model: pinhole-equidistant\n")).camera.model,
              DistortionModel::Equidistant);
    EXPECT_EQ(readMeta(meta("radtan", ok + "camera:\n  model: pinhole-radtan\n")).camera.model, DistortionModel::Radtan);
    const std::string f = meta("model", ok + "camera:\n  fx: 400\n  model: equidistant\n");
    simtest::expectInputError([&] { readMeta(f); },
                              {"meta.yaml:8:", "'camera.model'", "pinhole-radtan, pinhole-equidistant", "'equidistant'"});
  }
  {
    const std::string f = meta("unknown_top", ok + "x: 1\n");
    simtest::expectInputError([&] { readMeta(f); }, {"meta.yaml:6: unknown key 'x'"});
  }
  {
    const std::string f = meta("type", ok + "camera:\n  fx: wide\n");
    simtest::expectInputError([&] { readMeta(f); }, {"meta.yaml:7:", "'camera.fx'", "wide"});
  }
  {
    const std::string f = meta("quat", "rates: {imu: 100}\nextrinsics:\n  imu_T_dvl: {p: [0, 0, 0], q: [0, 0, 0, 2]}\n");
    simtest::expectInputError([&] { readMeta(f); }, {"meta.yaml:3:", "'extrinsics.imu_T_dvl.q'", "unit quaternion"});
  }
  {
    // Extrinsics are required only for sensors with data (tests/core/test_sensor_setup.cpp).
    const std::string f = meta("missing", "rates: {imu: 100}\n");
    EXPECT_NO_THROW(readMeta(f));
    const std::string g = meta("no_rates", "extrinsics: {}\n");
    simtest::expectInputError([&] { readMeta(g); }, {"meta.yaml", "required key 'rates'"});
  }
  {
    const std::string f = meta("p_len", "rates: {imu: 100}\nextrinsics:\n  imu_T_dvl: {p: [0, 0], q: [0, 0, 0, 1]}\n");
    simtest::expectInputError([&] { readMeta(f); }, {"meta.yaml:3:", "'extrinsics.imu_T_dvl.p'", "3 numbers"});
  }
  {
    const std::string f = meta("yaml", "rates: {imu: 100\n");
    simtest::expectInputError([&] { readMeta(f); }, {"meta.yaml:", "not valid YAML"});
  }
  {
    // Without beam_dirs the Janus geometry follows from the angle.
    const DatasetMeta m = readMeta(meta("janus", ok + "dvl: {beam_angle_deg: 20, beam_azimuth_deg: 0}\n"));
    EXPECT_NEAR(m.dvl.beam_dirs[1].y(), std::sin(20.0 * 3.14159265358979323846 / 180.0), 1e-15);
    EXPECT_NEAR(m.dvl.beam_dirs[1].z(), std::cos(20.0 * 3.14159265358979323846 / 180.0), 1e-15);
  }
}

TEST(DatasetIo, UrisAndSchemes) {
  const DatasetUri u = parseDatasetUri("synthetic:icewater?seed=1&duration=60&path=a%2Fb");
  EXPECT_EQ(u.scheme, "synthetic");
  EXPECT_EQ(u.what, "icewater");
  EXPECT_EQ(u.query.at("seed"), "1");
  EXPECT_EQ(u.query.at("duration"), "60");
  EXPECT_EQ(u.query.at("path"), "a/b");
  simtest::expectInputError([] { parseDatasetUri("synthetic:x?seed=1&seed=2"); }, {"'seed'", "twice"});
  simtest::expectInputError([] { parseDatasetUri("synthetic:x?seed"); }, {"'seed'", "key=value"});

  registerDatasetScheme("testscheme", [](const std::string& what, const std::map<std::string, std::string>& q) {
    Dataset ds;
    ds.meta.name = what + ":" + q.at("k");
    return ds;
  });
  EXPECT_EQ(openDataset("testscheme:abc?k=v").meta.name, "abc:v");
  EXPECT_EQ(openDataset("testscheme:abc?k=v").source, "testscheme:abc?k=v");
  simtest::expectInputError([] { openDataset("nosuchscheme:x"); }, {"nosuchscheme:x", "testscheme"});
  simtest::expectInputError([] { openDataset("/no/such/dir"); }, {"/no/such/dir", "no such file or directory"});
  sources::registerRecordingSources();  // the dataset folder is a registered source kind
  const std::string dir = simtest::freshDir("open_dir");
  writeDatasetDirectory(sampleDataset(), dir);
  EXPECT_EQ(openDataset(dir).imu.size(), 50u);
}

}  // namespace
}  // namespace dvio
