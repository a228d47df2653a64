// Recordings as sources (issue 12): the EuRoC fixture, Water Linked JSON logs, the ROS1 decoder on
// the Water Linked and Nortek drivers' messages (written here from their published .msg
// definitions), bag round trips with lz4 / bz2 / no compression, and bad bags.  Unit tests: they
// run under ASan+UBSan in CI too.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "dvio/camera_frame.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/dataset_io.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sources/sources.hpp"
#include "ros_msg.hpp"

namespace fs = std::filesystem;
using namespace dvio;
namespace ros = dvio::sources::ros;

namespace {

const std::string kEuroc = DVIO_SOURCE_DIR "/../shared/data/euroc-v1-01-micro";

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / fmt::format("dvio_sources_{}_{}", ::getpid(), name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void writeText(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << s;
}

/// Expects fn to throw an InputError whose message holds every one of `parts`.
template <class F>
std::string expectInputError(F&& fn, const std::vector<std::string>& parts) {
  try {
    fn();
  } catch (const InputError& e) {
    const std::string m = e.what();
    for (const auto& p : parts) EXPECT_NE(m.find(p), std::string::npos) << "'" << p << "' not in: " << m;
    return m;
  }
  ADD_FAILURE() << "no InputError";
  return {};
}

class Registered : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { sources::registerRecordingSources(); }
};

// ------------------------------------------------------------------ EuRoC
using Euroc = Registered;

TEST_F(Euroc, FixtureReadsWithExactStampsIntrinsicsAndTBS) {
  if (!fs::exists(kEuroc)) GTEST_SKIP() << kEuroc << " is absent (the shared EuRoC fixture)";
  SourcePtr src = openSource(kEuroc);  // a folder holding mav0/ is an EuRoC folder
  EXPECT_EQ(src->kind(), "EuRoC/ASL folder");
  const auto imu_ns = sources::readAslStamps(kEuroc + "/mav0/imu0/data.csv");
  const auto cam_ns = sources::readAslStamps(kEuroc + "/mav0/cam0/data.csv");
  ASSERT_EQ(imu_ns.size(), 29120u);
  ASSERT_EQ(cam_ns.size(), 95u);
  const std::int64_t origin = src->meta().time_origin_ns;
  EXPECT_EQ(origin, imu_ns.front());

  ImuReaderPtr imu = src->openImu();
  ImuSample s;
  size_t n = 0;
  while (imu->next(s)) {
    ASSERT_LT(n, imu_ns.size());
    EXPECT_EQ(origin + std::llround(s.t * 1e9), imu_ns[n]) << "IMU row " << n;
    ++n;
  }
  EXPECT_EQ(n, 29120u);
  // First row of imu0/data.csv: w = (-0.0020943951023931952, 0.017453292519943295, 0.07749261878854824).
  ImuReaderPtr again = src->openImu();
  ASSERT_TRUE(again->next(s));
  EXPECT_EQ(s.w.x(), -0.0020943951023931952);
  EXPECT_EQ(s.a.x(), 9.0874956666666655);

  StreamReaderPtr cam = src->openStream(mtype::kCamera);
  ASSERT_TRUE(cam);
  n = 0;
  while (MeasurementPtr m = cam->next()) {
    ASSERT_LT(n, cam_ns.size());
    EXPECT_EQ(origin + std::llround(m->t * 1e9), cam_ns[n]) << "frame " << n;
    if (n == 0) {
      const cv::Mat img = static_cast<const CameraFrame&>(*m).image();
      EXPECT_EQ(img.cols, 752);
      EXPECT_EQ(img.rows, 480);
    }
    ++n;
  }
  EXPECT_EQ(n, 95u);

  const auto& c = src->meta().camera;  // cam0/sensor.yaml
  EXPECT_EQ(c.width, 752);
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.fx, 458.654);
  EXPECT_EQ(c.fy, 457.296);
  EXPECT_EQ(c.cx, 367.215);
  EXPECT_EQ(c.cy, 248.375);
  EXPECT_EQ(c.dist[0], -0.28340811);
  EXPECT_EQ(c.dist[3], 1.76187114e-05);
  // T_BS of cam0 (imu0's T_BS is the identity): imu_T_cam = T_BS.
  Mat3 R;
  R << 0.0148655429818, -0.999880929698, 0.00414029679422, 0.999557249008, 0.0149672133247, 0.025715529948,
      -0.0257744366974, 0.00375618835797, 0.999660727178;
  EXPECT_LT((src->meta().imu_T_cam.R() - R).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(src->meta().imu_T_cam.p, Vec3(-0.0216401454975, -0.064676986768, 0.00981073058949));
  EXPECT_EQ(src->meta().imu_noise.gyro_noise, 1.6968e-04);
  EXPECT_EQ(src->meta().imu_noise.accel_walk, 3.0000e-3);
  EXPECT_EQ(src->meta().imu_rate, 200.0);

  const auto gt = src->groundtruth();  // state_groundtruth_estimate0/data.csv, 20 Hz
  ASSERT_EQ(gt.size(), 2895u);
  EXPECT_EQ(origin + std::llround(gt[0].t * 1e9), 1403715273262142976LL);
  EXPECT_EQ(gt[0].p, Vec3(0.878895, 2.1834, 0.948427));
  EXPECT_NEAR(gt[0].q.w(), 0.069433, 1e-5);
  // `euroc:PATH` names the kind explicitly; mav0/ itself works too.
  EXPECT_EQ(openSource("euroc:" + kEuroc)->kind(), "EuRoC/ASL folder");
  EXPECT_EQ(openSource(kEuroc + "/mav0")->meta().time_origin_ns, origin);
}

TEST_F(Euroc, KalibrModelsMapAndBadFilesAreOneSentenceErrors) {
  const fs::path d = scratch("euroc_bad");
  writeText(d / "mav0/imu0/data.csv", "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n1000,0,0,0,0,0,9.8\n2000,0,0,0,0,0,9.8\n");
  writeText(d / "mav0/cam0/data.csv", "#timestamp [ns],filename\n1000,a.png\n");
  const std::string cam_yaml =
      "%YAML:1.0\nT_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, "
      "0.0, 0.0, 1.0]\nrate_hz: 20\nresolution: [640, 480]\ncamera_model: pinhole\nintrinsics: [400, 400, 320, "
      "240]\ndistortion_model: equidistant\ndistortion_coefficients: [0.1, 0.01, 0.0, 0.0]\n";
  writeText(d / "mav0/cam0/sensor.yaml", cam_yaml);
  // Kalibr's equidistant (fisheye) model maps to pinhole-equidistant with its four coefficients.
  {
    SourcePtr eq = sources::openEuroc(d.string());
    EXPECT_EQ(eq->meta().camera.model, dvio::DistortionModel::Equidistant);
    EXPECT_EQ(eq->meta().camera.dist[0], 0.1);
    EXPECT_EQ(eq->meta().camera.dist[1], 0.01);
  }
  std::string fov = cam_yaml;
  fov.replace(fov.find("equidistant"), 11, "fov");
  writeText(d / "mav0/cam0/sensor.yaml", fov);
  expectInputError([&] { sources::openEuroc(d.string()); }, {"sensor.yaml:10:", "'fov'", "equidistant"});
  std::string ok = cam_yaml;
  ok.replace(ok.find("equidistant"), 11, "radial-tangential");
  writeText(d / "mav0/cam0/sensor.yaml", ok);
  SourcePtr src = sources::openEuroc(d.string());
  EXPECT_EQ(src->meta().camera.fx, 400.0);
  EXPECT_EQ(src->meta().camera.model, dvio::DistortionModel::Radtan);
  writeText(d / "mav0/imu0/data.csv", "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n1000,0,0,0,0,0,9.8\n900,0,0,0,0,0,x\n");
  expectInputError([&] { readAll(*sources::openEuroc(d.string())); }, {"imu0/data.csv:3:", "must increase"});
  fs::remove_all(d);
}

// ------------------------------------------------------------------ Water Linked JSON lines
std::string report(long tov_us, double vx, bool valid, bool beam2_valid) {
  return fmt::format(
      R"({{"time": 100.5, "vx": {}, "vy": -0.25, "vz": 0.125, "fom": 0.002, "covariance": [[1e-4, 1e-6, 0], [1e-6, )"
      R"(2e-4, 0], [0, 0, 3e-4]], "altitude": 2.5, "transducers": [{{"id": 0, "velocity": 0.1, "distance": 2.6, )"
      R"("rssi": -30, "nsd": -90, "beam_valid": true}}, {{"id": 1, "velocity": 0.1, "distance": 2.7, "rssi": -30, )"
      R"("nsd": -90, "beam_valid": true}}, {{"id": 2, "velocity": 0.1, "distance": 2.8, "rssi": -30, "nsd": -90, )"
      R"("beam_valid": {}}}, {{"id": 3, "velocity": 0.1, "distance": 2.9, "rssi": -30, "nsd": -90, "beam_valid": )"
      R"(true}}], "velocity_valid": {}, "status": 0, "format": "json_v3", "type": "velocity", "time_of_validity": )"
      R"({}, "time_of_transmission": {}}})",
      vx, beam2_valid ? "true" : "false", valid ? "true" : "false", tov_us, tov_us + 200000);
}

using WaterLinked = Registered;

TEST_F(WaterLinked, ReportsDecodeInvalidAreCountedBadLinesAreErrorsOrSkipped) {
  const fs::path d = scratch("wl");
  const std::int64_t origin = 1638191471000000000LL;
  std::string log;
  log += report(1638191471500000, 0.5, true, true) + "\n";                  // line 1
  log += R"({"ts": 49056.809, "x": 1, "type": "position_local", "status": 0})" "\n";  // line 2: dead reckoning
  log += report(1638191471700000, 0.75, false, true) + "\n";                // line 3: invalid
  log += "wrz,0.1,0.2\n";                                                   // line 4: not JSON
  log += report(1638191471900000, 1.0, true, false) + "\n";                 // line 5
  log += report(1638191472100000, 1.0, true, true).substr(0, 120) + "\n";   // line 6: cut off
  writeText(d / "dvl_a50.jsonl", log);
  const std::string path = (d / "dvl_a50.jsonl").string();

  {  // strict: the non-JSON line is an error naming file and line
    StreamReaderPtr r = sources::openWaterLinkedJson(path, mtype::kDvl, origin, {});
    ASSERT_TRUE(r->next());
    ASSERT_TRUE(r->next());
    expectInputError([&] { r->next(); }, {path + ":4:", "is not JSON"});
  }
  {  // skipping: counted
    sources::JsonLogOptions o;
    o.skip_bad_lines = true;
    sources::JsonLogStats st;
    StreamReaderPtr r = sources::openWaterLinkedJson(path, mtype::kDvl, origin, o, &st);
    std::vector<MeasurementPtr> ms;
    while (MeasurementPtr m = r->next()) ms.push_back(m);
    ASSERT_EQ(ms.size(), 3u);
    EXPECT_EQ(st.reports, 3);
    EXPECT_EQ(st.invalid, 1);
    EXPECT_EQ(st.skipped_lines, 2);  // the non-JSON line and the cut-off last line
    EXPECT_EQ(st.other_reports, 1);
    const auto& a = static_cast<const DvlVelocity&>(*ms[0]);
    EXPECT_EQ(a.t, 0.5);  // (1638191471500000 µs - origin) exactly
    EXPECT_EQ(a.v, Vec3(0.5, -0.25, 0.125));
    EXPECT_TRUE(a.valid);
    EXPECT_EQ(a.cov(0, 0), 1e-4);
    EXPECT_EQ(a.cov(1, 0), 1e-6);
    EXPECT_EQ(a.cov(2, 2), 3e-4);
    EXPECT_FALSE(static_cast<const DvlVelocity&>(*ms[1]).valid);
    EXPECT_EQ(ms[1]->t, 0.7);
  }
  {  // the truncated last line alone is an error too, at its line, unless skipped
    sources::JsonLogOptions o;
    StreamReaderPtr r = sources::openWaterLinkedJson(path, mtype::kDvlBeams, origin, o);
    std::string msg;
    long n = 0;
    try {
      while (r->next()) ++n;
    } catch (const InputError& e) {
      msg = e.what();
    }
    EXPECT_NE(msg.find(":4:"), std::string::npos) << msg;
  }
  {  // issue 24: a last line without its end of line and not a whole object is left out and said
    const fs::path d2 = scratch("wl_cut");
    std::string cut_log = report(1638191471500000, 0.5, true, true) + "\n" + report(1638191471700000, 0.75, true, true) +
                          "\n" + report(1638191471900000, 1.0, true, true).substr(0, 90);
    writeText(d2 / "dvl_a50.jsonl", cut_log);
    const std::string p2 = (d2 / "dvl_a50.jsonl").string();
    sources::JsonLogOptions o;
    std::vector<std::string> notes;
    o.note = [&](const std::string& s) { notes.push_back(s); };
    StreamReaderPtr r = sources::openWaterLinkedJson(p2, mtype::kDvl, origin, o);
    long n = 0;
    while (r->next()) ++n;
    EXPECT_EQ(n, 2);
    ASSERT_EQ(notes.size(), 1u);
    EXPECT_NE(notes[0].find(p2 + ":3: the last line has no end of line"), std::string::npos) << notes[0];
    fs::remove_all(d2);
  }
  {  // ranges: beam_valid false is no return
    sources::JsonLogOptions o;
    o.skip_bad_lines = true;
    StreamReaderPtr r = sources::openWaterLinkedJson(path, mtype::kDvlBeams, origin, o);
    MeasurementPtr m0 = r->next(), m1 = r->next(), m2 = r->next();
    ASSERT_TRUE(m2);
    EXPECT_EQ(static_cast<const DvlBeamRanges&>(*m0).range[2], 2.8);
    EXPECT_TRUE(std::isnan(static_cast<const DvlBeamRanges&>(*m2).range[2]));
    EXPECT_EQ(static_cast<const DvlBeamRanges&>(*m2).range[3], 2.9);
    EXPECT_EQ(r->next(), nullptr);
  }
  {  // as the DVL stream of a dataset folder, beside imu.csv
    DatasetMeta meta;
    meta.time_origin_ns = origin;
    meta.extra["dvl_a50.skip_bad_lines"] = "true";
    writeMeta((d / "meta.yaml").string(), meta);
    writeText(d / "imu.csv", "t,wx,wy,wz,ax,ay,az\n0.0,0,0,0,0,0,9.8\n0.01,0,0,0,0,0,9.8\n");
    SourcePtr src = openSource(d.string());
    const auto info = src->info(mtype::kDvl);
    ASSERT_TRUE(info);
    EXPECT_EQ(info->format, "Water Linked JSON lines");
    const Dataset ds = readAll(*src);
    EXPECT_EQ(ds.streams.at(mtype::kDvl).size(), 3u);
    EXPECT_EQ(ds.streams.at(mtype::kDvlBeams).size(), 3u);
    writeText(d / "dvl.csv", "t,vx,vy,vz,valid\n0.5,0,0,0,1\n");
    expectInputError([&] { openSource(d.string()); }, {"dvl.csv", "dvl_a50.jsonl", "'dvl'"});
  }
  fs::remove_all(d);
}

// ------------------------------------------------------------------ ROS1 decoding and bags
TEST(RosMsg, Md5MatchesRosForStandardTypes) {
  // md5sums ROS publishes for these types (rosmsg md5).
  EXPECT_EQ(ros::md5Of("std_msgs/String"), "992ce8a1687cec8c8bd883ec73ca41d1");
  EXPECT_EQ(ros::md5OfDefinition("std_msgs/Header", "uint32 seq\ntime stamp\nstring frame_id\n"),
            "2176decaecbce78abc3b96ef049fabed");
  EXPECT_EQ(ros::md5Of("sensor_msgs/Imu"), "6a62c6daae103f4ff57a132d6f95cec2");
  EXPECT_EQ(ros::md5OfText(""), "d41d8cd98f00b204e9800998ecf8427e");
}

/// The drivers' published message definitions, as a bag stores them (../shared/spec/NOTES.md).
const std::string kSep = "================================================================================\n";
const std::string kHeaderDef = kSep + "MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n";
const std::string kVec3Def = kSep + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
const std::string kA50Def =
    "Header header\nfloat64 time\ngeometry_msgs/Vector3 velocity\nfloat64 fom\nfloat64 altitude\nDVLBeam[] beams\n"
    "bool velocity_valid\nint64 status\nstring form\n" +
    kHeaderDef + kVec3Def + kSep +
    "MSG: waterlinked_a50_ros_driver/DVLBeam\nint64 id\nfloat64 velocity\nfloat64 distance\nfloat64 rssi\n"
    "float64 nsd\nbool valid\n";
const std::string kNortekDef =
    "Header header\nfloat32 dt_1\nfloat32 dt_2\ngeometry_msgs/Vector3 speed\nfloat32 figure_of_merit\n"
    "float32[4] vertical_distance\n" +
    kHeaderDef + kVec3Def;

std::vector<std::uint8_t> a50(std::uint32_t seq, std::int64_t ns, const Vec3& v, bool valid,
                              const std::array<bool, 4>& beam_valid) {
  ros::Encoder e;
  e.header(seq, ns, "dvl");
  e.f64(0.2);  // time
  e.f64(v.x()), e.f64(v.y()), e.f64(v.z());
  e.f64(0.001), e.f64(3.0);  // fom, altitude
  e.u32(4);
  for (int i = 0; i < 4; ++i) {
    e.i64(3 - i);  // beams listed in reverse: the id says which is which
    e.f64(0.01), e.f64(3.0 + 0.1 * (3 - i)), e.f64(-30.0), e.f64(-90.0);
    e.boolean(beam_valid[static_cast<size_t>(3 - i)]);
  }
  e.boolean(valid);
  e.i64(0);
  e.string("json_v3");
  return e.buf;
}

std::vector<std::uint8_t> nortek(std::uint32_t seq, std::int64_t ns, const Vec3& v, const std::array<float, 4>& d) {
  ros::Encoder e;
  e.header(seq, ns, "dvl");
  e.f32(0.1f), e.f32(0.1f);
  e.f64(v.x()), e.f64(v.y()), e.f64(v.z());
  e.f32(0.002f);
  for (float x : d) e.f32(x);
  return e.buf;
}

std::vector<std::uint8_t> imuMsg(std::uint32_t seq, std::int64_t ns) {
  ros::Encoder e;
  e.header(seq, ns, "imu");
  for (int i = 0; i < 4; ++i) e.f64(i == 3 ? 1.0 : 0.0);
  for (int i = 0; i < 9; ++i) e.f64(0.0);
  e.f64(0.01), e.f64(0.02), e.f64(0.03);
  for (int i = 0; i < 9; ++i) e.f64(0.0);
  e.f64(0.1), e.f64(0.2), e.f64(9.8);
  for (int i = 0; i < 9; ++i) e.f64(0.0);
  return e.buf;
}

ConfigNode topicsConfig(const fs::path& dir, const std::string& yaml) {
  writeText(dir / "topics.yaml", yaml);
  ConfigNode root = loadConfigFile((dir / "topics.yaml").string());
  return *root.find("topics");
}

using Bag = Registered;

TEST_F(Bag, WaterLinkedAndNortekDriverMessagesDecode) {
  const fs::path d = scratch("drivers");
  const std::string bag = (d / "drivers.bag").string();
  const std::int64_t t0 = 1600000000LL * 1000000000LL;
  {
    sources::BagWriter w(bag, "lz4");
    for (int k = 0; k < 20; ++k)
      w.write("/imu/data", "sensor_msgs/Imu", ros::definitionOf("sensor_msgs/Imu"), t0 + k * 5000000LL,
              imuMsg(static_cast<std::uint32_t>(k), t0 + k * 5000000LL));
    // Header stamps 30 ms before the receive time: the stamps are used.
    w.write("/dvl/a50", "waterlinked_a50_ros_driver/DVL", kA50Def, t0 + 50000000LL,
            a50(0, t0 + 20000000LL, Vec3(0.5, -0.25, 0.125), true, {true, true, false, true}));
    w.write("/dvl/a50", "waterlinked_a50_ros_driver/DVL", kA50Def, t0 + 80000000LL,
            a50(1, t0 + 50000000LL, Vec3(9.0, 9.0, 9.0), false, {false, false, false, false}));
    w.write("/dvl/nortek", "nortek_dvl/DVL", kNortekDef, t0 + 60000000LL,
            nortek(0, t0 + 60000000LL, Vec3(0.25, 0.5, -0.125), {2.5f, 0.0f, 3.25f, -1.0f}));
    w.write("/dvl/nortek", "nortek_dvl/DVL", kNortekDef, t0 + 70000000LL,
            nortek(1, t0 + 70000000LL, Vec3(-32.768, -32.768, -32.768), {2.5f, 2.5f, 2.5f, 2.5f}));
    w.close();
  }
  writeText(d / "rig.yaml", "rates: {imu: 200}\nextrinsics:\n  imu_T_dvl: {p: [0, 0, 0], q: [0, 0, 0, 1]}\n"
                           "  imu_T_cam: {p: [0, 0, 0], q: [0, 0, 0, 1]}\n  dvl_T_pressure: {p: [0, 0, 0], q: [0, 0, 0, 1]}\n");
  {
    const ConfigNode topics =
        topicsConfig(d, "topics:\n  meta: rig.yaml\n  imu: /imu/data\n  dvl: /dvl/a50\n  dvl_beams: /dvl/a50\n");
    SourceOptions so;
    so.topics = &topics;
    SourcePtr src = openSource(bag, so);
    EXPECT_EQ(src->meta().time_origin_ns, t0);
    const Dataset ds = readAll(*src);
    ASSERT_EQ(ds.imu.size(), 20u);
    EXPECT_EQ(ds.imu[3].t, 0.015);
    EXPECT_EQ(ds.imu[3].w, Vec3(0.01, 0.02, 0.03));
    const auto& v = ds.streams.at(mtype::kDvl);
    ASSERT_EQ(v.size(), 2u);
    const auto& v0 = static_cast<const DvlVelocity&>(*v[0]);
    EXPECT_EQ(v0.t, 0.02);  // header stamp, not the receive time 0.05
    EXPECT_EQ(v0.v, Vec3(0.5, -0.25, 0.125));
    EXPECT_TRUE(v0.valid);
    EXPECT_FALSE(static_cast<const DvlVelocity&>(*v[1]).valid);
    const auto& r0 = static_cast<const DvlBeamRanges&>(*ds.streams.at(mtype::kDvlBeams)[0]);
    EXPECT_EQ(r0.range[0], 3.0);
    EXPECT_EQ(r0.range[1], 3.1);
    EXPECT_TRUE(std::isnan(r0.range[2]));  // valid: false
    EXPECT_EQ(r0.range[3], 3.3);
  }
  {
    const ConfigNode topics = topicsConfig(
        d, "topics:\n  meta: rig.yaml\n  stamps: receive\n  dvl: /dvl/nortek\n  dvl_beams: /dvl/nortek\n");
    SourceOptions so;
    so.topics = &topics;
    const Dataset ds = readAll(*openSource(bag, so));
    const auto& v = ds.streams.at(mtype::kDvl);
    ASSERT_EQ(v.size(), 2u);
    const auto& v0 = static_cast<const DvlVelocity&>(*v[0]);
    EXPECT_EQ(v0.t, 0.06);
    EXPECT_EQ(v0.v, Vec3(0.25, 0.5, -0.125));
    EXPECT_TRUE(v0.valid);
    EXPECT_FALSE(static_cast<const DvlVelocity&>(*v[1]).valid);  // -32.768: Nortek's "no velocity"
    const auto& r0 = static_cast<const DvlBeamRanges&>(*ds.streams.at(mtype::kDvlBeams)[0]);
    EXPECT_EQ(r0.range[0], 2.5);
    EXPECT_TRUE(std::isnan(r0.range[1]));
    EXPECT_EQ(r0.range[2], 3.25);
    EXPECT_TRUE(std::isnan(r0.range[3]));
  }
  {  // a mapped topic of the wrong type, a missing topic, a missing meta
    const ConfigNode wrong = topicsConfig(d, "topics:\n  meta: rig.yaml\n  dvl: /imu/data\n");
    SourceOptions so;
    so.topics = &wrong;
    expectInputError([&] { openSource(bag, so); }, {bag, "'/imu/data'", "sensor_msgs/Imu", "'dvl'"});
    const ConfigNode missing = topicsConfig(d, "topics:\n  meta: rig.yaml\n  pressure: /depth\n");
    so.topics = &missing;
    expectInputError([&] { openSource(bag, so); }, {bag, "'/depth'", "topics.pressure"});
    expectInputError([&] { openSource(bag); }, {bag, "/dvio/meta", "topics.meta"});
    const ConfigNode typo = topicsConfig(d, "topics:\n  meta: rig.yaml\n  dvll: /dvl/a50\n");
    so.topics = &typo;
    expectInputError([&] { openSource(bag, so); }, {"topics.yaml:3:", "topics.dvll", "did you mean"});
  }
  fs::remove_all(d);
}

/// A small run in memory with every standard stream, stamps exact in ns.
Dataset sampleDataset() {
  Dataset ds;
  ds.source = "memory";
  ds.meta.name = "sample";
  ds.meta.camera.width = 8;
  ds.meta.camera.height = 6;
  for (int k = 0; k <= 200; ++k)
    ds.imu.push_back({k / 100.0, Vec3(1e-3 * k, -0.1 / 3.0, 2e-7), Vec3(0.1, 0.2 * k, 9.80733 + 1.0 / 7.0)});
  for (int k = 0; k < 8; ++k) {
    ds.streams[mtype::kDvl].push_back(std::make_shared<DvlVelocity>(0.25 * k, Vec3(0.1 * k, 1.0 / 3.0, -0.2), k != 3));
    std::array<double, 4> r{1.5 + k, 2.5, std::numeric_limits<double>::quiet_NaN(), 4.0 / 3.0};
    ds.streams[mtype::kDvlBeams].push_back(std::make_shared<DvlBeamRanges>(0.25 * k, r));
  }
  ds.streams[mtype::kPressure].push_back(std::make_shared<PressureReading>(0.5, 140542.123456789));
  ds.streams[mtype::kPressure].push_back(std::make_shared<PressureReading>(1.0, 140500.5));
  for (int k = 0; k < 5; ++k) {
    std::vector<FeatureObservation> obs = {{k, 0.1 * k, -0.2}, {100 + k, 1.0 / 3.0, 0.25}};
    ds.streams[mtype::kFeatures].push_back(std::make_shared<FeatureFrame>(k / 20.0, obs));
    cv::Mat img(6, 8, CV_8UC1);
    for (int i = 0; i < img.rows * img.cols; ++i) img.data[i] = static_cast<uchar>(i * 5 + k);
    ds.streams[mtype::kCamera].push_back(std::make_shared<CameraFrame>(k / 20.0, "", [img]() { return img.clone(); }));
  }
  for (int k = 0; k < 4; ++k) ds.groundtruth.push_back({k / 2.0, Vec3(k, -k, 0.5), Quat(1.0, 0.0, 0.0, 0.0)});
  return ds;
}

template <class T>
const T& at(const Dataset& ds, const std::string& s, size_t i) {
  return static_cast<const T&>(*ds.streams.at(s).at(i));
}

TEST_F(Bag, RoundTripWithLz4Bz2AndNoCompressionKeepsEveryValue) {
  const fs::path d = scratch("roundtrip");
  const Dataset a = sampleDataset();
  SourcePtr mem = memorySource(std::make_shared<const Dataset>(a));
  for (const std::string comp : {"lz4", "bz2", "none"}) {
    SCOPED_TRACE(comp);
    const std::string bag = (d / (comp + ".bag")).string();
    sources::BagWriteOptions o;
    o.compression = comp;
    o.chunk_bytes = 2048;  // several chunks
    sources::writeBag(*mem, bag, o);
    SourcePtr src = openSource(bag);  // no topics: the bag's own meta and standard topics
    EXPECT_EQ(src->kind(), "ROS1 bag");
    const Dataset b = readAll(*src);
    ASSERT_EQ(b.imu.size(), a.imu.size());
    for (size_t i = 0; i < a.imu.size(); ++i) {
      EXPECT_EQ(b.imu[i].t, a.imu[i].t);
      EXPECT_EQ(b.imu[i].w, a.imu[i].w);
      EXPECT_EQ(b.imu[i].a, a.imu[i].a);
    }
    ASSERT_EQ(b.streams.at(mtype::kDvl).size(), 8u);
    for (size_t i = 0; i < 8; ++i) {
      EXPECT_EQ(at<DvlVelocity>(b, mtype::kDvl, i).t, at<DvlVelocity>(a, mtype::kDvl, i).t);
      EXPECT_EQ(at<DvlVelocity>(b, mtype::kDvl, i).valid, i != 3);
      if (i != 3) {
        EXPECT_EQ(at<DvlVelocity>(b, mtype::kDvl, i).v, at<DvlVelocity>(a, mtype::kDvl, i).v);
      }
      const auto& rb = at<DvlBeamRanges>(b, mtype::kDvlBeams, i);
      EXPECT_EQ(rb.range[0], 1.5 + static_cast<double>(i));
      EXPECT_TRUE(std::isnan(rb.range[2]));
      EXPECT_EQ(rb.range[3], 4.0 / 3.0);
    }
    EXPECT_EQ(at<PressureReading>(b, mtype::kPressure, 0).pascal, 140542.123456789);
    ASSERT_EQ(b.streams.at(mtype::kFeatures).size(), 5u);
    EXPECT_EQ(at<FeatureFrame>(b, mtype::kFeatures, 3).observations[1].id, 103);
    EXPECT_EQ(at<FeatureFrame>(b, mtype::kFeatures, 3).observations[1].u, 1.0 / 3.0);
    ASSERT_EQ(b.streams.at(mtype::kCamera).size(), 5u);
    const cv::Mat ia = at<CameraFrame>(a, mtype::kCamera, 2).image(), ib = at<CameraFrame>(b, mtype::kCamera, 2).image();
    ASSERT_EQ(ib.size(), ia.size());
    EXPECT_EQ(cv::countNonZero(ia != ib), 0);
    ASSERT_EQ(b.groundtruth.size(), 4u);
    EXPECT_EQ(b.groundtruth[3].p, Vec3(3, -3, 0.5));
    EXPECT_EQ(b.meta.camera.width, 8);
    // info sees the same streams with counts from the index
    const auto topics = sources::bagTopics(*src);
    EXPECT_GE(topics.size(), 7u);
  }
  fs::remove_all(d);
}

// ------------------------------------------------------------------ bad bags
std::string readFile(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
void writeFile(const std::string& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }


// ------------------------------------------------------------------ the container, walked by the test
// A minimal walk of a bag's top-level records, written here from the format's description
// (wiki.ros.org/Bags/Format/2.0) and independent of sources/src/bag_file.cpp: what a cut-off bag
// must give back is computed from it.
std::uint32_t le32(const std::string& b, size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = v << 8 | static_cast<unsigned char>(b[at + static_cast<size_t>(i)]);
  return v;
}
/// The header fields of the record at `at` of `b` (none when it does not fit).
std::map<std::string, std::string> fieldsAt(const std::string& b, size_t at, size_t& end) {
  std::map<std::string, std::string> f;
  if (at + 4 > b.size()) return f;
  const std::uint32_t hl = le32(b, at);
  if (at + 8 + hl > b.size()) return f;
  const size_t dl = le32(b, at + 4 + hl);
  if (at + 8 + hl + dl > b.size()) return f;
  for (size_t p = at + 4; p < at + 4 + hl;) {
    const std::uint32_t n = le32(b, p);
    const std::string kv = b.substr(p + 4, n);
    f[kv.substr(0, kv.find('='))] = kv.substr(kv.find('=') + 1);
    p += 4 + n;
  }
  end = at + 8 + hl + dl;
  return f;
}
/// Byte of the first chunk record (after the version line and the 4096-byte bag header).
size_t firstChunkRecord(const std::string& b) {
  size_t end = 0;
  fieldsAt(b, 13, end);
  return end;
}
struct CompleteChunks {
  size_t end = 0;      ///< end of the last complete record (a chunk, its index records, index records)
  long messages = 0;   ///< message data records in complete (uncompressed) chunks
  long chunks = 0;
};
/// The complete chunks of the first `size` bytes of an uncompressed bag.
CompleteChunks completeChunks(const std::string& all, size_t size) {
  const std::string b = all.substr(0, size);
  CompleteChunks c;
  size_t at = firstChunkRecord(b);
  c.end = at;
  while (true) {
    size_t end = 0;
    const auto f = fieldsAt(b, at, end);
    if (f.empty()) break;
    const std::string op = f.at("op");
    if (op == "\x05") {  // (connection and chunk info records of a cut index section count as read)
      ++c.chunks;
      const size_t data = end - le32(b, at + 4 + le32(b, at));
      for (size_t p = data; p < end;) {
        size_t e = 0;
        const std::string inner = b.substr(0, end);
        const auto g = fieldsAt(inner, p, e);
        if (g.at("op") == "\x02") ++c.messages;
        p = e;
      }
    }
    c.end = at = end;
  }
  return c;
}

TEST_F(Bag, BadBagsAreOneSentenceErrorsNamingFileAndTopic) {
  const fs::path d = scratch("bad");
  SourcePtr mem = memorySource(std::make_shared<const Dataset>(sampleDataset()));
  const std::string good = (d / "good.bag").string();
  sources::BagWriteOptions o;
  o.compression = "lz4";
  o.chunk_bytes = 1024;
  sources::writeBag(*mem, good, o);
  const std::string bytes = readFile(good);
  const size_t chunk = firstChunkRecord(bytes);

  // Not a bag at all.
  const std::string text = (d / "text.bag").string();
  writeFile(text, "#ROSBAG V2.0\nthis is not a bag");
  expectInputError([&] { readAll(*openSource(text)); }, {text});

  // A chunk of garbage: the bytes of a chunk's body overwritten.
  {
    std::string g = bytes;
    ASSERT_NE(chunk, std::string::npos);
    for (size_t i = chunk + 200; i < std::min(g.size(), chunk + 900); ++i) g[i] = static_cast<char>((i * 131) & 0xff);
    const std::string garbage = (d / "garbage.bag").string();
    writeFile(garbage, g);
    expectInputError([&] { readAll(*openSource(garbage)); }, {garbage});
  }
  // An unknown compression in every chunk header ("lz4" -> "zip", same length).
  {
    std::string g = bytes;
    size_t n = 0;
    for (size_t p = g.find("compression=lz4"); p != std::string::npos; p = g.find("compression=lz4", p + 1), ++n)
      g.replace(p + 12, 3, "zip");
    ASSERT_GT(n, 0u);
    const std::string unknown = (d / "unknown.bag").string();
    writeFile(unknown, g);
    // Found when the bag is opened, at the first chunk's byte.
    expectInputError([&] { readAll(*openSource(unknown)); },
                     {unknown, fmt::format("at byte {}", chunk), "compression 'zip'"});
  }
  fs::remove_all(d);
}


TEST_F(Bag, CutOffBagsReadUpToTheirLastCompleteChunk) {
  const fs::path d = scratch("cut");
  const Dataset a = sampleDataset();
  SourcePtr mem = memorySource(std::make_shared<const Dataset>(a));
  const std::string whole = (d / "whole.bag").string();
  sources::BagWriteOptions o;
  o.compression = "none";  // so that the test's own walk can count the messages of each chunk
  o.chunk_bytes = 1024;
  sources::writeBag(*mem, whole, o);
  const std::string bytes = readFile(whole);
  const Dataset all = readAll(*openSource(whole));
  long previous = 0;
  for (const int pct : {30, 60, 90}) {
    SCOPED_TRACE(pct);
    const size_t size = bytes.size() * static_cast<size_t>(pct) / 100;
    const CompleteChunks want = completeChunks(bytes, size);
    ASSERT_GT(want.chunks, 0);
    const std::string cut = (d / fmt::format("cut{}.bag", pct)).string();
    writeFile(cut, bytes.substr(0, size));
    SourcePtr src = openSource(cut);
    long messages = 0;
    for (const auto& t : sources::bagTopics(*src)) messages += t.count;
    EXPECT_EQ(messages, want.messages);
    EXPECT_GE(messages, previous);
    previous = messages;
    // What is read is the whole bag's beginning, value for value.
    const Dataset b = readAll(*src);
    ASSERT_GT(b.imu.size(), 0u);
    ASSERT_LE(b.imu.size(), all.imu.size());  // all of them when the cut falls in the index
    if (pct < 90) {
      EXPECT_LT(b.imu.size(), all.imu.size());
    }
    for (size_t i = 0; i < b.imu.size(); ++i) {
      EXPECT_EQ(b.imu[i].t, all.imu[i].t);
      EXPECT_EQ(b.imu[i].w, all.imu[i].w);
    }
    double last = b.imu.back().t;
    for (const auto& [k, v] : b.streams)
      if (!v.empty()) last = std::max(last, v.back()->t);
    for (const auto& g : b.groundtruth) last = std::max(last, g.t);
    // One warning: why, the span read and the bytes lost.
    const std::vector<std::string> w = src->warnings();
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NE(w[0].find(cut + ": the bag has no index"), std::string::npos) << w[0];
    EXPECT_NE(w[0].find(fmt::format(" .. {:.3f} s", last)), std::string::npos) << w[0];
    EXPECT_NE(w[0].find(fmt::format("{} of {} bytes", size - want.end, size)), std::string::npos) << w[0];
    EXPECT_NE(w[0].find(fmt::format("{} chunk{},", want.chunks, want.chunks == 1 ? "" : "s")), std::string::npos) << w[0];
  }
  // The same with lz4 chunks (decompressed to find their messages): a prefix of the whole bag.
  o.compression = "lz4";
  const std::string lz4 = (d / "whole_lz4.bag").string();
  sources::writeBag(*mem, lz4, o);
  const std::string lb = readFile(lz4);
  const std::string cut = (d / "cut_lz4.bag").string();
  writeFile(cut, lb.substr(0, lb.size() * 6 / 10));
  const Dataset c = readAll(*openSource(cut));
  ASSERT_GT(c.imu.size(), 10u);
  ASSERT_LT(c.imu.size(), all.imu.size());
  for (size_t i = 0; i < c.imu.size(); ++i) EXPECT_EQ(c.imu[i].a, all.imu[i].a);
  // An intact bag has no warning.
  EXPECT_TRUE(openSource(whole)->warnings().empty());
  fs::remove_all(d);
}

TEST_F(Bag, BrokenContainersAreOneSentenceErrorsWithTheByte) {
  // The bag that crashed rosbag_storage (an index entry outside its chunk), kept from fuzzing.
  const std::string planted = DVIO_SOURCE_DIR "/fuzz/regressions/bag_container/chunk_index_outside_chunk.bag";
  SourceOptions so;
  so.need_meta = false;
  const std::string m = expectInputError([&] { readAll(*openSource(planted, so)); },
                                         {planted + ": not a readable ROS1 bag: at byte ", "outside its chunk"});
  EXPECT_EQ(std::count(m.begin(), m.end(), '\n'), 0) << m;
  EXPECT_EQ(m.back(), '.') << m;

  const fs::path d = scratch("broken");
  SourcePtr mem = memorySource(std::make_shared<const Dataset>(sampleDataset()));
  const std::string good = (d / "good.bag").string();
  sources::BagWriteOptions o;
  o.compression = "bz2";
  o.chunk_bytes = 1024;
  sources::writeBag(*mem, good, o);
  const std::string bytes = readFile(good);
  const size_t chunk = firstChunkRecord(bytes);
  auto broken = [&](const std::string& name, std::string b, const std::vector<std::string>& parts) {
    const std::string p = (d / name).string();
    writeFile(p, b);
    std::vector<std::string> with = parts;
    with.push_back(p + ": not a readable ROS1 bag: ");
    expectInputError([&] { readAll(*openSource(p)); }, with);
  };
  auto put32 = [](std::string& b, size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) b[at + static_cast<size_t>(i)] = static_cast<char>((v >> (8 * i)) & 0xff);
  };
  {  // a chunk's header length beyond the file
    std::string b = bytes;
    put32(b, chunk, 0x7fffffff);
    broken("header_len.bag", b, {fmt::format("at byte {}", chunk)});
  }
  {  // the first chunk's data length one byte short: its index data is looked for a byte early
    std::string b = bytes;
    const size_t dl = chunk + 4 + le32(b, chunk);
    const size_t end = dl + 4 + le32(b, dl);
    put32(b, dl, le32(b, dl) - 1);
    broken("data_len.bag", b, {fmt::format("at byte {}", end - 1)});
  }
  {  // a bz2 chunk whose data is garbage
    std::string b = bytes;
    const size_t data = chunk + 8 + le32(b, chunk);
    for (size_t i = data + 10; i < data + 60; ++i) b[i] = static_cast<char>(i * 7);
    broken("bz2.bag", b, {fmt::format("at byte {}", chunk), "does not decompress"});
  }
  {  // the version line
    broken("version.bag", "#ROSBAG V1.2\n" + bytes.substr(13), {"at byte 0", "version line is '#ROSBAG V1.2'"});
  }
  fs::remove_all(d);
}

TEST_F(Bag, MessagesWithAnInvalidReceiveTimeAreCountedNotPrinted) {
  const fs::path d = scratch("t0");
  const std::string bag = (d / "t0.bag").string();
  {
    sources::BagWriter w(bag, "none");
    const std::string type = "geometry_msgs/PoseStamped";
    for (int k = 0; k < 3; ++k) {
      ros::Encoder e;
      e.u32(static_cast<std::uint32_t>(k + 11));                // header.seq
      e.u32(static_cast<std::uint32_t>(1700000000 + k));       // header.stamp
      e.u32(123456789u);
      e.string("map");
      for (double v : {1.5 + k, -2.25, 0.75, 0.125, 0.25, 0.5, 0.8}) e.f64(v);
      // The first message at 1 ns, patched to 0 below (rosbag_storage refuses to write t = 0).
      w.write("/ground_truth", type, ros::definitionOf(type), k == 0 ? 1 : 1700000000LL * 1000000000LL + k * 1000000000LL,
              e.buf);
    }
    w.close();
  }
  std::string b = readFile(bag);
  const std::string one_ns("\x00\x00\x00\x00\x01\x00\x00\x00", 8), zero(8, '\0');
  size_t patched = 0;
  for (size_t p = b.find(one_ns); p != std::string::npos; p = b.find(one_ns, p + 8), ++patched) b.replace(p, 8, zero);
  ASSERT_GE(patched, 2u);  // the message record and its index entry (and the chunk's start time)
  writeFile(bag, b);
  testing::internal::CaptureStderr();
  SourceOptions so;
  so.need_meta = false;
  SourcePtr src = openSource(bag, so);
  const auto topics = sources::bagTopics(*src);
  const std::vector<StampedPose> gt = src->groundtruth();
  const std::string printed = testing::internal::GetCapturedStderr();
  EXPECT_EQ(printed, "");
  ASSERT_EQ(topics.size(), 1u);
  EXPECT_EQ(topics[0].count, 2);
  EXPECT_EQ(gt.size(), 2u);
  const std::vector<std::string> w = src->warnings();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("1 message with a receive time of 0"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("1 on /ground_truth"), std::string::npos) << w[0];
  fs::remove_all(d);
}

}  // namespace
