// meta.yaml (docs/dataset.md): the rig description of a dataset folder, also carried by the bags
// dvio writes (/dvio/meta).  Read by the one strict YAML reader (yaml_section.hpp): every input
// error names the file, the line and the key.
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "dvio/error.hpp"
#include "dvio/runtime/yaml_section.hpp"
#include "dvio/sources/folder.hpp"
#include "folder_files.hpp"

namespace dvio {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr auto kAny = YamlSection::Bound::Any;
constexpr auto kPositive = YamlSection::Bound::Positive;
constexpr auto kNonNegative = YamlSection::Bound::NonNegative;

// ------------------------------------------------------------------ reading, section by section

/// An image size or other small integer: an integer that fits an int.
int smallInt(YamlSection& s, const std::string& k, int def) {
  const std::int64_t v = s.integer(k, def);
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    s.fail(k, fmt::format("should be an integer but is '{}'", v));
  return static_cast<int>(v);
}

Extrinsic readExtrinsic(YamlSection s) {
  Extrinsic e;
  const std::vector<double> p = s.nums("p", {}, 3, true);
  const std::vector<double> q = s.nums("q", {}, 4, true);
  e.p = Vec3(p[0], p[1], p[2]);
  const Quat qq(q[3], q[0], q[1], q[2]);
  if (std::abs(qq.norm() - 1.0) > 1e-3)
    s.fail("q", fmt::format("should be a unit quaternion [x, y, z, w] (its norm is {})", qq.norm()));
  // Keep the numbers as written when they are unit to rounding, so a file reads back bit-exactly.
  e.q = std::abs(qq.norm() - 1.0) < 1e-12 ? qq : qq.normalized();
  s.finish();
  return e;
}

void readTimeOrigin(YamlSection& top, DatasetMeta& m) {
  const ConfigNode* v = top.raw("time_origin_ns");
  if (!v) return;
  try {
    if (v->kind == ConfigNode::Kind::Scalar) {
      m.time_origin_ns = YAML::Node(v->scalar).as<std::int64_t>();
      return;
    }
  } catch (const std::exception&) {
  }
  top.fail("time_origin_ns", fmt::format("should be an integer number of nanoseconds but is '{}'",
                                         v->kind == ConfigNode::Kind::Scalar ? v->scalar : "not a scalar"));
}

void readRates(YamlSection s, DatasetMeta& m) {
  m.imu_rate = s.positive("imu", m.imu_rate, true);
  s.numbers({{"dvl", &m.dvl_rate, kPositive}, {"pressure", &m.pressure_rate, kPositive},
             {"camera", &m.camera_rate, kPositive}});
  s.finish();
}

void readExtrinsics(YamlSection s, DatasetMeta& m) {
  // Each extrinsic is required only when its sensor's data are present (requireCalibration).
  for (auto [key, dst] : {std::pair{"imu_T_dvl", &m.imu_T_dvl}, std::pair{"imu_T_cam", &m.imu_T_cam},
                          std::pair{"dvl_T_pressure", &m.dvl_T_pressure}})
    if (s.has(key)) *dst = readExtrinsic(s.sub(key));
  s.finish();
}

void readCamera(YamlSection s, CameraModel& c) {
  if (s.has("model")) {
    const std::string name = s.str("model", "");
    const std::optional<DistortionModel> model = cameraModelFromName(name);
    if (!model) s.fail("model", fmt::format("must be one of {} (it is '{}')", cameraModelNames(), name));
    c.model = *model;
  }
  c.width = smallInt(s, "width", c.width);
  c.height = smallInt(s, "height", c.height);
  if (c.width <= 0 || c.height <= 0)
    throw InputError(fmt::format("{}: keys 'camera.width' and 'camera.height' must be positive.", s.where()));
  c.fx = s.positive("fx", c.fx);
  c.fy = s.positive("fy", c.fy);
  c.cx = s.num("cx", c.cx);
  c.cy = s.num("cy", c.cy);
  const std::vector<double> d = s.nums("distortion", {}, 4);
  for (size_t i = 0; i < d.size(); ++i) c.dist[i] = d[i];
  s.finish();
}

/// Four unit vectors (a unit to rounding is kept as written, so that a file reads back bit-exactly).
void readBeamDirs(const YamlSection& s, const ConfigNode& dirs, DvlGeometry& dvl) {
  if (dirs.kind != ConfigNode::Kind::Seq || dirs.seq.size() != 4)
    throw InputError(fmt::format("{}: key 'dvl.beam_dirs' should be a list of 4 unit vectors.", dirs.where()));
  for (size_t i = 0; i < 4; ++i) {
    const std::vector<double> b = s.asNums(dirs.seq[i], "dvl.beam_dirs", 3);
    const Vec3 v(b[0], b[1], b[2]);
    if (std::abs(v.norm() - 1.0) > 1e-3)
      throw InputError(fmt::format("{}: beam {} of 'dvl.beam_dirs' is not a unit vector (norm {}).",
                                   dirs.seq[i].where(), i + 1, v.norm()));
    dvl.beam_dirs[i] = std::abs(v.norm() - 1.0) < 1e-12 ? v : v.normalized();
  }
}

void readDvl(YamlSection s, DvlGeometry& dvl) {
  dvl.beam_angle_deg = s.positive("beam_angle_deg", dvl.beam_angle_deg);
  const double az = s.num("beam_azimuth_deg", 45.0);
  if (const ConfigNode* dirs = s.raw("beam_dirs")) {
    readBeamDirs(s, *dirs, dvl);
  } else {
    // Janus geometry from the angle: beams 90° apart in azimuth, starting at beam_azimuth_deg.
    const double a = dvl.beam_angle_deg * kPi / 180.0;
    for (size_t i = 0; i < 4; ++i) {
      const double b = (az + 90.0 * static_cast<double>(i)) * kPi / 180.0;
      dvl.beam_dirs[i] = Vec3(std::sin(a) * std::cos(b), std::sin(a) * std::sin(b), std::cos(a));
    }
  }
  s.finish();
}

void readEnvironment(YamlSection s, DatasetMeta& m) {
  s.numbers({{"water_density", &m.water_density, kPositive}, {"gravity", &m.gravity, kPositive},
             {"atmosphere_pa", &m.atmosphere_pa, kAny}});
  s.finish();
}

void readNoise(YamlSection s, DatasetMeta& m) {
  auto& imu = m.imu_noise;
  s.numbers({{"gyro_noise", &imu.gyro_noise, kNonNegative}, {"accel_noise", &imu.accel_noise, kNonNegative},
             {"gyro_walk", &imu.gyro_walk, kNonNegative}, {"accel_walk", &imu.accel_walk, kNonNegative},
             {"dvl_velocity_sigma", &m.dvl_velocity_sigma, kNonNegative},
             {"dvl_range_sigma", &m.dvl_range_sigma, kNonNegative}, {"pressure_sigma", &m.pressure_sigma, kNonNegative},
             {"pixel_sigma", &m.pixel_sigma, kNonNegative}, {"gyro_bias", &m.imu_gyro_bias, kNonNegative},
             {"accel_bias", &m.imu_accel_bias, kNonNegative}});
  s.finish();
}

void readLimits(YamlSection s, DatasetMeta& m) {
  // The IMU's full scale (its data sheet): samples beyond it are rejected (docs/reliability.md).
  // Absent: 0, the run config's or the kernel's default range.
  m.imu_gyro_range = s.has("gyro_range") ? s.positive("gyro_range", 0.0) : 0.0;
  m.imu_accel_range = s.has("accel_range") ? s.positive("accel_range", 0.0) : 0.0;
  s.finish();
}

void readTimeOffsets(YamlSection s, DatasetMeta& m) {
  m.time_offset_dvl = m.time_offset_camera = m.time_offset_pressure = 0.0;
  s.numbers({{"dvl", &m.time_offset_dvl, kAny}, {"camera", &m.time_offset_camera, kAny},
             {"pressure", &m.time_offset_pressure, kAny}});
  s.finish();
}

void readExtra(YamlSection& top, DatasetMeta& m) {
  const ConfigNode* x = top.raw("extra");
  if (!x) return;
  if (!x->isMap()) throw InputError(fmt::format("{}: key 'extra' should be a map of strings.", x->where()));
  for (const auto& [k, v] : x->map) {
    if (v.kind != ConfigNode::Kind::Scalar)
      throw InputError(fmt::format("{}: key 'extra.{}' should be a single value.", v.where(), k));
    m.extra[k] = v.scalar;
  }
}

DatasetMeta metaFromTree(const ConfigNode& root, const std::string& path) {
  if (!root.isMap()) throw InputError(path + ": meta.yaml should be a map of keys.");
  DatasetMeta m;
  YamlSection top(&root, "", path, &m.given);
  m.name = top.str("name", "");
  readTimeOrigin(top, m);
  readRates(top.sub("rates", true), m);
  readExtrinsics(top.sub("extrinsics"), m);
  readCamera(top.sub("camera"), m.camera);
  readDvl(top.sub("dvl"), m.dvl);
  readEnvironment(top.sub("environment"), m);
  readNoise(top.sub("noise"), m);
  readLimits(top.sub("limits"), m);
  readTimeOffsets(top.sub("time_offsets"), m);
  readExtra(top, m);
  top.finish();
  return m;
}

// ------------------------------------------------------------------ writing

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20)
          out += fmt::format("\\x{:02x}", static_cast<unsigned char>(c));
        else
          out += c;
    }
  }
  return out + "\"";
}

std::string extrinsicYaml(const Extrinsic& e) {
  return fmt::format("{{p: [{}, {}, {}], q: [{}, {}, {}, {}]}}", e.p.x(), e.p.y(), e.p.z(), e.q.x(), e.q.y(), e.q.z(),
                     e.q.w());
}

void noiseYaml(std::back_insert_iterator<fmt::memory_buffer> out, const DatasetMeta& m) {
  fmt::format_to(out,
                 "noise:\n  gyro_noise: {}  # rad/s/sqrt(Hz)\n  accel_noise: {}  # m/s^2/sqrt(Hz)\n"
                 "  gyro_walk: {}  # rad/s^2/sqrt(Hz)\n  accel_walk: {}  # m/s^3/sqrt(Hz)\n"
                 "  dvl_velocity_sigma: {}  # m/s per axis\n  dvl_range_sigma: {}  # m\n"
                 "  pressure_sigma: {}  # Pa\n  pixel_sigma: {}  # px\n",
                 m.imu_noise.gyro_noise, m.imu_noise.accel_noise, m.imu_noise.gyro_walk, m.imu_noise.accel_walk,
                 m.dvl_velocity_sigma, m.dvl_range_sigma, m.pressure_sigma, m.pixel_sigma);
  if (m.imu_gyro_bias > 0.0) fmt::format_to(out, "  gyro_bias: {}  # rad/s, turn-on bias (1 sigma)\n", m.imu_gyro_bias);
  if (m.imu_accel_bias > 0.0) fmt::format_to(out, "  accel_bias: {}  # m/s^2, turn-on bias (1 sigma)\n", m.imu_accel_bias);
  if (m.imu_gyro_range > 0.0 || m.imu_accel_range > 0.0) {
    fmt::format_to(out, "limits:  # IMU full scale per axis\n");
    if (m.imu_gyro_range > 0.0) fmt::format_to(out, "  gyro_range: {}  # rad/s\n", m.imu_gyro_range);
    if (m.imu_accel_range > 0.0) fmt::format_to(out, "  accel_range: {}  # m/s^2\n", m.imu_accel_range);
  }
}

}  // namespace

DatasetMeta readMeta(const std::string& path) {
  return metaFromTree(readYamlFile(path, "the dataset description"), path);
}

DatasetMeta parseMeta(const std::string& text, const std::string& origin) {
  return metaFromTree(readYamlText(text, origin), origin);
}

void writeMeta(const std::string& path, const DatasetMeta& m) {
  const std::string text = metaYaml(m);
  fmt::memory_buffer b;
  b.append(text.data(), text.data() + text.size());
  folder::writeFile(path, b);
}

std::string metaYaml(const DatasetMeta& m) {
  fmt::memory_buffer b;
  auto out = std::back_inserter(b);
  fmt::format_to(out, "# dvio dataset description (docs/dataset.md).  SI units; angles in files are radians\n");
  fmt::format_to(out, "# except where a key ends in _deg.  A_T_B is the pose of frame B in frame A:\n");
  fmt::format_to(out, "# q = R_BtoA as a Hamilton quaternion [x, y, z, w], p = B's origin in A (m).\n");
  fmt::format_to(out, "name: {}\n", quoted(m.name));
  if (m.time_origin_ns != 0)
    fmt::format_to(out, "time_origin_ns: {}  # recording clock at t = 0 (ns): stamps are exact to the ns\n",
                   m.time_origin_ns);
  fmt::format_to(out, "rates:  # Hz\n  imu: {}\n  dvl: {}\n  pressure: {}\n  camera: {}\n", m.imu_rate, m.dvl_rate,
                 m.pressure_rate, m.camera_rate);
  fmt::format_to(out, "extrinsics:\n  imu_T_dvl: {}\n  imu_T_cam: {}\n  dvl_T_pressure: {}\n", extrinsicYaml(m.imu_T_dvl),
                 extrinsicYaml(m.imu_T_cam), extrinsicYaml(m.dvl_T_pressure));
  const auto& c = m.camera;
  fmt::format_to(out,
                 "camera:\n  model: {}  # distortion [{}]\n  width: {}\n  height: {}\n"
                 "  fx: {}\n  fy: {}\n  cx: {}\n  cy: {}\n  distortion: [{}, {}, {}, {}]\n",
                 toString(c.model), distortionCoefficientNames(c.model), c.width, c.height, c.fx, c.fy, c.cx, c.cy,
                 c.dist[0], c.dist[1], c.dist[2], c.dist[3]);
  fmt::format_to(out, "dvl:\n  beam_angle_deg: {}\n  beam_dirs:  # unit vectors in the DVL frame\n", m.dvl.beam_angle_deg);
  for (const Vec3& d : m.dvl.beam_dirs) fmt::format_to(out, "    - [{}, {}, {}]\n", d.x(), d.y(), d.z());
  fmt::format_to(out, "environment:\n  water_density: {}  # kg/m^3\n  gravity: {}  # m/s^2\n  atmosphere_pa: {}\n",
                 m.water_density, m.gravity, m.atmosphere_pa);
  noiseYaml(out, m);
  fmt::format_to(out, "time_offsets:  # t_IMU = t_sensor + t_d (s)\n  dvl: {}\n  camera: {}\n  pressure: {}\n",
                 m.time_offset_dvl, m.time_offset_camera, m.time_offset_pressure);
  if (!m.extra.empty()) {
    fmt::format_to(out, "extra:\n");
    for (const auto& [k, v] : m.extra) fmt::format_to(out, "  {}: {}\n", quoted(k), quoted(v));
  }
  return fmt::to_string(b);
}

// ------------------------------------------------------------------ calibration present

void requireCalibration(const Dataset& ds, const std::string& meta_file) {
  requireCalibration(
      ds.meta,
      [&](const std::string& type) {
        const auto it = ds.streams.find(type);
        return it != ds.streams.end() && !it->second.empty();
      },
      meta_file);
}

void requireCalibration(const DatasetMeta& meta, const std::function<bool(const std::string&)>& has,
                        const std::string& meta_file) {
  // Where the section sits in the file, for the message (the whole file when it has none).
  auto where = [&](const std::string& section) {
    const auto it = meta.given.find(section);
    return it != meta.given.end() ? it->second : meta_file;
  };
  auto need = [&](const std::string& key, const std::string& section, const std::string& why) {
    if (!meta.given.count(key))
      throw InputError(fmt::format("{}: required key '{}' is missing ({}).", where(section), key, why));
  };
  const bool dvl = has(mtype::kDvl) || has(mtype::kDvlBeams), pressure = has(mtype::kPressure);
  const bool camera = has(mtype::kCamera) || has(mtype::kFeatures);
  const std::string dvl_why = has(mtype::kDvl) ? "the dataset has DVL velocities" : "the dataset has DVL ranges";
  if (dvl) need("extrinsics.imu_T_dvl", "extrinsics", dvl_why);
  // The pressure sensor's position is given in the DVL frame (the paper's rig), hence both.
  if (pressure) {
    need("extrinsics.imu_T_dvl", "extrinsics", "the dataset has pressure readings, located through the DVL frame");
    need("extrinsics.dvl_T_pressure", "extrinsics", "the dataset has pressure readings");
  }
  if (camera) {
    const std::string why = has(mtype::kCamera) ? "the dataset has camera images" : "the dataset has feature tracks";
    need("extrinsics.imu_T_cam", "extrinsics", why);
    for (const char* k : {"width", "height", "fx", "fy", "cx", "cy"}) need(std::string("camera.") + k, "camera", why);
  }
}

}  // namespace dvio
