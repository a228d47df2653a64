// Dataset directory reader/writer (PRODUCT.md §5, docs/dataset.md) and the registry of in-process
// dataset sources.  Every input error names the file, line and key or field at fault.
#include "dvio/runtime/dataset_io.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <tuple>
#include <limits>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <thread>

#include "dvio/camera_frame.hpp"
#include "dvio/csv.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace dvio {

namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

// ------------------------------------------------------------------ meta.yaml: strict reading

/// One map of meta.yaml: remembers the keys it was asked for; finish() rejects any other key.
class MetaSection {
 public:
  MetaSection(const YAML::Node& n, std::string path, const std::string& file,
              std::map<std::string, std::string>* given = nullptr)
      : n_(n), path_(std::move(path)), file_(&file), given_(given) {
    if (n_ && !n_.IsNull() && !n_.IsMap())
      throw InputError(fmt::format("{}: '{}' should be a map of keys.", where(n_), path_));
  }

  std::string keyPath(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }
  std::string where(const YAML::Node& n) const {
    const YAML::Mark m = n.Mark();
    return m.is_null() ? *file_ : fmt::format("{}:{}", *file_, m.line + 1);
  }
  YAML::Node raw(const std::string& k) {
    known_.insert(k);
    if (!n_ || !n_.IsMap()) return YAML::Node();
    const YAML::Node& cn = n_;  // const lookup: never inserts the key
    YAML::Node v = cn[k];
    if (given_ && v && !v.IsNull()) (*given_)[keyPath(k)] = where(v);
    return v;
  }
  bool present() const { return n_ && n_.IsMap(); }
  [[noreturn]] void missing(const std::string& k) const {
    throw InputError(fmt::format("{}: required key '{}' is missing.", present() ? where(n_) : *file_, keyPath(k)));
  }

  double num(const std::string& k, double def, bool required = false) {
    const YAML::Node v = raw(k);
    if (!v || v.IsNull()) {
      if (required) missing(k);
      return def;
    }
    return asNum(v, keyPath(k));
  }
  double positive(const std::string& k, double def, bool required = false) {
    const YAML::Node v = raw(k);
    const double x = num(k, def, required);
    if (!(x > 0.0))
      throw InputError(fmt::format("{}: key '{}' must be positive (it is {}).", v ? where(v) : *file_, keyPath(k), x));
    return x;
  }
  int integer(const std::string& k, int def) {
    const YAML::Node v = raw(k);
    if (!v || v.IsNull()) return def;
    try {
      if (v.IsScalar()) return v.as<int>();
    } catch (const YAML::Exception&) {
    }
    throw InputError(fmt::format("{}: key '{}' should be an integer but is '{}'.", where(v), keyPath(k),
                                 v.IsScalar() ? v.Scalar() : std::string("not a scalar")));
  }
  std::string str(const std::string& k, const std::string& def) {
    const YAML::Node v = raw(k);
    if (!v || v.IsNull()) return def;
    if (!v.IsScalar()) throw InputError(fmt::format("{}: key '{}' should be a string.", where(v), keyPath(k)));
    return v.Scalar();
  }
  std::vector<double> nums(const std::string& k, size_t size, bool required) {
    const YAML::Node v = raw(k);
    if (!v || v.IsNull()) {
      if (required) missing(k);
      return {};
    }
    return asNums(v, keyPath(k), size);
  }
  MetaSection sub(const std::string& k, bool required = false) {
    const YAML::Node v = raw(k);
    if (required && (!v || v.IsNull())) missing(k);
    return MetaSection(v, keyPath(k), *file_, given_);
  }
  void finish() const {
    if (!present()) return;
    for (auto it = n_.begin(); it != n_.end(); ++it) {
      const std::string k = it->first.Scalar();
      if (!known_.count(k)) throw InputError(fmt::format("{}: unknown key '{}'.", where(it->first), keyPath(k)));
    }
  }
  double asNum(const YAML::Node& v, const std::string& kp) const {
    if (v.IsScalar()) {
      try {
        const double x = v.as<double>();
        if (std::isfinite(x)) return x;
      } catch (const YAML::Exception&) {
      }
    }
    throw InputError(fmt::format("{}: key '{}' should be a finite number but is '{}'.", where(v), kp,
                                 v.IsScalar() ? v.Scalar() : std::string("not a scalar")));
  }
  std::vector<double> asNums(const YAML::Node& v, const std::string& kp, size_t size) const {
    if (!v.IsSequence() || v.size() != size)
      throw InputError(fmt::format("{}: key '{}' should be a list of {} numbers.", where(v), kp, size));
    std::vector<double> out;
    for (size_t i = 0; i < v.size(); ++i) out.push_back(asNum(v[i], kp));
    return out;
  }
  const YAML::Node& node() const { return n_; }

 private:
  YAML::Node n_;
  std::string path_;
  const std::string* file_;
  std::map<std::string, std::string>* given_;
  std::set<std::string> known_;
};

Extrinsic readExtrinsic(MetaSection s) {
  Extrinsic e;
  const std::vector<double> p = s.nums("p", 3, true);
  const std::vector<double> q = s.nums("q", 4, true);
  e.p = Vec3(p[0], p[1], p[2]);
  const Quat qq(q[3], q[0], q[1], q[2]);
  if (std::abs(qq.norm() - 1.0) > 1e-3)
    throw InputError(fmt::format("{}: key '{}' should be a unit quaternion [x, y, z, w] (its norm is {}).",
                                 s.where(s.node()["q"]), s.keyPath("q"), qq.norm()));
  // Keep the numbers as written when they are unit to rounding, so a file reads back bit-exactly.
  e.q = std::abs(qq.norm() - 1.0) < 1e-12 ? qq : qq.normalized();
  s.finish();
  return e;
}

// ------------------------------------------------------------------ meta.yaml: writing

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

// ------------------------------------------------------------------ CSV helpers

void writeFile(const std::string& path, const fmt::memory_buffer& buf) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw InputError(path + ": cannot write the file.");
  const size_t n = std::fwrite(buf.data(), 1, buf.size(), f);
  const bool ok = n == buf.size() && std::fclose(f) == 0;
  if (!ok) throw InputError(path + ": writing the file failed (disk full?).");
}

/// Checks that the row's time is finite and increases (or, when `allow_equal`, does not decrease).
void checkTime(const CsvReader& r, double t, double& prev, bool allow_equal) {
  if (!std::isfinite(t)) throw r.error(0, "is not a finite time.");
  if (std::isfinite(prev) && (allow_equal ? t < prev : t <= prev))
    throw r.error(0, fmt::format("must {} ({} after {}).", allow_equal ? "not decrease" : "increase", t, prev));
  prev = t;
}

void checkFinite(const CsvReader& r, const std::vector<double>& v, size_t from, size_t to) {
  for (size_t i = from; i < to; ++i)
    if (!std::isfinite(v[i])) throw r.error(i, "is not a finite number.");
}

template <class T>
const T& as(const MeasurementPtr& m, const std::string& file) {
  const T* p = dynamic_cast<const T*>(m.get());
  if (!p) throw Error(fmt::format("{}: a measurement of stream '{}' has the wrong type.", file, m->type));
  return *p;
}

std::mutex& registryMutex() {
  static std::mutex m;
  return m;
}
std::map<std::string, DatasetGenerator>& registry() {
  static std::map<std::string, DatasetGenerator> r;
  return r;
}

std::string percentDecode(const std::string& s, const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%') {
      if (i + 2 >= s.size() || !std::isxdigit(static_cast<unsigned char>(s[i + 1])) ||
          !std::isxdigit(static_cast<unsigned char>(s[i + 2])))
        throw InputError(fmt::format("dataset '{}': bad percent escape in '{}'.", uri, s));
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

}  // namespace

// ==================================================================== meta.yaml

namespace {
DatasetMeta metaFromYaml(const YAML::Node& root, const std::string& path);
}

DatasetMeta readMeta(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path + ": cannot open the dataset description.");
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("{}:{}: not valid YAML: {}.", path, e.mark.line + 1, e.msg));
  }
  return metaFromYaml(root, path);
}

DatasetMeta parseMeta(const std::string& text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("{}:{}: not valid YAML: {}.", origin, e.mark.line + 1, e.msg));
  }
  return metaFromYaml(root, origin);
}

namespace {
DatasetMeta metaFromYaml(const YAML::Node& root, const std::string& path) {
  if (!root.IsMap()) throw InputError(path + ": meta.yaml should be a map of keys.");
  DatasetMeta m;
  MetaSection top(root, "", path, &m.given);
  m.name = top.str("name", "");
  {
    const YAML::Node v = top.raw("time_origin_ns");
    if (v && !v.IsNull()) {
      try {
        m.time_origin_ns = v.as<std::int64_t>();
      } catch (const YAML::Exception&) {
        throw InputError(fmt::format("{}: key 'time_origin_ns' should be an integer number of nanoseconds but is '{}'.",
                                     top.where(v), v.IsScalar() ? v.Scalar() : std::string("not a scalar")));
      }
    }
  }
  {
    MetaSection s = top.sub("rates", true);
    m.imu_rate = s.positive("imu", m.imu_rate, true);
    m.dvl_rate = s.positive("dvl", m.dvl_rate);
    m.pressure_rate = s.positive("pressure", m.pressure_rate);
    m.camera_rate = s.positive("camera", m.camera_rate);
    s.finish();
  }
  {
    // Each extrinsic is required only when its sensor's data are present (requireCalibration).
    MetaSection s = top.sub("extrinsics");
    for (auto [key, dst] : {std::pair{"imu_T_dvl", &m.imu_T_dvl}, std::pair{"imu_T_cam", &m.imu_T_cam},
                            std::pair{"dvl_T_pressure", &m.dvl_T_pressure}}) {
      const YAML::Node e = s.raw(key);
      if (e && !e.IsNull()) *dst = readExtrinsic(s.sub(key));
    }
    s.finish();
  }
  {
    MetaSection s = top.sub("camera");
    auto& c = m.camera;
    if (const YAML::Node v = s.raw("model"); v && !v.IsNull()) {
      const std::optional<DistortionModel> model = cameraModelFromName(s.str("model", ""));
      if (!model)
        throw InputError(fmt::format("{}: key 'camera.model' must be one of {} (it is '{}').", s.where(v),
                                     cameraModelNames(), v.Scalar()));
      c.model = *model;
    }
    c.width = s.integer("width", c.width);
    c.height = s.integer("height", c.height);
    if (c.width <= 0 || c.height <= 0)
      throw InputError(fmt::format("{}: keys 'camera.width' and 'camera.height' must be positive.", s.where(s.node())));
    c.fx = s.positive("fx", c.fx);
    c.fy = s.positive("fy", c.fy);
    c.cx = s.num("cx", c.cx);
    c.cy = s.num("cy", c.cy);
    const std::vector<double> d = s.nums("distortion", 4, false);
    if (!d.empty())
      for (size_t i = 0; i < 4; ++i) c.dist[i] = d[i];
    s.finish();
  }
  {
    MetaSection s = top.sub("dvl");
    m.dvl.beam_angle_deg = s.positive("beam_angle_deg", m.dvl.beam_angle_deg);
    const double az = s.num("beam_azimuth_deg", 45.0);
    const YAML::Node dirs = s.raw("beam_dirs");
    if (dirs && !dirs.IsNull()) {
      if (!dirs.IsSequence() || dirs.size() != 4)
        throw InputError(fmt::format("{}: key 'dvl.beam_dirs' should be a list of 4 unit vectors.", s.where(dirs)));
      for (size_t i = 0; i < 4; ++i) {
        const std::vector<double> b = s.asNums(dirs[i], "dvl.beam_dirs", 3);
        const Vec3 v(b[0], b[1], b[2]);
        if (std::abs(v.norm() - 1.0) > 1e-3)
          throw InputError(fmt::format("{}: beam {} of 'dvl.beam_dirs' is not a unit vector (norm {}).",
                                       s.where(dirs[i]), i + 1, v.norm()));
        m.dvl.beam_dirs[i] = std::abs(v.norm() - 1.0) < 1e-12 ? v : v.normalized();
      }
    } else {
      // Janus geometry from the angle: beams 90° apart in azimuth, starting at beam_azimuth_deg.
      const double a = m.dvl.beam_angle_deg * kPi / 180.0;
      for (size_t i = 0; i < 4; ++i) {
        const double b = (az + 90.0 * static_cast<double>(i)) * kPi / 180.0;
        m.dvl.beam_dirs[i] = Vec3(std::sin(a) * std::cos(b), std::sin(a) * std::sin(b), std::cos(a));
      }
    }
    s.finish();
  }
  {
    MetaSection s = top.sub("environment");
    m.water_density = s.positive("water_density", m.water_density);
    m.gravity = s.positive("gravity", m.gravity);
    m.atmosphere_pa = s.num("atmosphere_pa", m.atmosphere_pa);
    s.finish();
  }
  {
    MetaSection s = top.sub("noise");
    auto nn = [&](const char* k, double def) {
      const double x = s.num(k, def);
      if (x < 0.0) throw InputError(fmt::format("{}: key 'noise.{}' must not be negative.", s.where(s.node()[k]), k));
      return x;
    };
    m.imu_noise.gyro_noise = nn("gyro_noise", m.imu_noise.gyro_noise);
    m.imu_noise.accel_noise = nn("accel_noise", m.imu_noise.accel_noise);
    m.imu_noise.gyro_walk = nn("gyro_walk", m.imu_noise.gyro_walk);
    m.imu_noise.accel_walk = nn("accel_walk", m.imu_noise.accel_walk);
    m.dvl_velocity_sigma = nn("dvl_velocity_sigma", m.dvl_velocity_sigma);
    m.dvl_range_sigma = nn("dvl_range_sigma", m.dvl_range_sigma);
    m.pressure_sigma = nn("pressure_sigma", m.pressure_sigma);
    m.pixel_sigma = nn("pixel_sigma", m.pixel_sigma);
    m.imu_gyro_bias = nn("gyro_bias", m.imu_gyro_bias);
    m.imu_accel_bias = nn("accel_bias", m.imu_accel_bias);
    s.finish();
  }
  {
    // The IMU's full scale (its data sheet): samples beyond it are rejected (docs/reliability.md).
    MetaSection s = top.sub("limits");
    auto lim = [&](const char* k) {
      const double x = s.num(k, 0.0);
      if (const YAML::Node v = s.raw(k); v && !v.IsNull() && !(x > 0.0))
        throw InputError(fmt::format("{}: key 'limits.{}' must be positive.", s.where(v), k));
      return x;
    };
    m.imu_gyro_range = lim("gyro_range");
    m.imu_accel_range = lim("accel_range");
    s.finish();
  }
  {
    MetaSection s = top.sub("time_offsets");
    m.time_offset_dvl = s.num("dvl", 0.0);
    m.time_offset_camera = s.num("camera", 0.0);
    m.time_offset_pressure = s.num("pressure", 0.0);
    s.finish();
  }
  {
    const YAML::Node x = top.raw("extra");
    if (x && !x.IsNull()) {
      if (!x.IsMap()) throw InputError(fmt::format("{}: key 'extra' should be a map of strings.", top.where(x)));
      for (auto it = x.begin(); it != x.end(); ++it) {
        if (!it->second.IsScalar())
          throw InputError(fmt::format("{}: key 'extra.{}' should be a single value.", top.where(it->second),
                                       it->first.Scalar()));
        m.extra[it->first.Scalar()] = it->second.Scalar();
      }
    }
  }
  top.finish();
  return m;
}
}  // namespace

void writeMeta(const std::string& path, const DatasetMeta& m) {
  const std::string text = metaYaml(m);
  fmt::memory_buffer b;
  b.append(text.data(), text.data() + text.size());
  writeFile(path, b);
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
  fmt::format_to(out, "time_offsets:  # t_IMU = t_sensor + t_d (s)\n  dvl: {}\n  camera: {}\n  pressure: {}\n",
                 m.time_offset_dvl, m.time_offset_camera, m.time_offset_pressure);
  if (!m.extra.empty()) {
    fmt::format_to(out, "extra:\n");
    for (const auto& [k, v] : m.extra) fmt::format_to(out, "  {}: {}\n", quoted(k), quoted(v));
  }
  return fmt::to_string(b);
}

// ==================================================================== directory source

namespace {

std::mutex& folderMutex() {
  static std::mutex m;
  return m;
}
std::vector<FolderStream>& folderStreams() {
  static std::vector<FolderStream> f;
  return f;
}

/// Base of the CSV stream readers: the file, its CsvReader and the origin of the current row.
/// What the readers of a folder left out of damaged files (a CSV file's cut-off last row), for
/// Source::warnings(); shared by the source and its readers, which may outlive each other.
struct FolderNotes {
  std::mutex m;
  std::vector<std::string> lines;
  void add(const std::string& s) {
    std::lock_guard<std::mutex> lk(m);
    if (std::find(lines.begin(), lines.end(), s) == lines.end()) lines.push_back(s);
  }
};
using FolderNotesPtr = std::shared_ptr<FolderNotes>;

struct CsvStream {
  CsvStream(const std::string& path, const std::vector<std::string>& cols, FolderNotesPtr notes = {})
      : file(std::make_shared<const std::string>(path)), r(path, cols), notes(std::move(notes)) {}
  Origin origin(long line) const { return Origin{file, line}; }
  /// The next row into v; false at the end, where a cut-off last row is noted.
  bool next() {
    if (r.next(v)) return true;
    if (notes && !r.cutOff().empty()) notes->add(r.cutOff());
    return false;
  }
  std::shared_ptr<const std::string> file;
  CsvReader r;
  FolderNotesPtr notes;
  std::vector<double> v;
  double prev = std::numeric_limits<double>::quiet_NaN();
};

class ImuCsvReader final : public ImuReader {
 public:
  ImuCsvReader(const std::string& path, FolderNotesPtr notes)
      : c_(path, {"t", "wx", "wy", "wz", "ax", "ay", "az"}, std::move(notes)) {}
  bool next(ImuSample& s) override {
    if (!c_.next()) return false;
    const auto& v = c_.v;
    checkTime(c_.r, v[0], c_.prev, false);
    checkFinite(c_.r, v, 1, 7);
    s = {v[0], Vec3(v[1], v[2], v[3]), Vec3(v[4], v[5], v[6])};
    line_ = c_.r.line();
    return true;
  }
  Origin origin() const override { return c_.origin(line_); }

 private:
  CsvStream c_;
  long line_ = 0;
};

/// One row, one measurement: `make` checks the row and builds it.
class RowCsvReader final : public StreamReader {
 public:
  using Make = std::function<MeasurementPtr(const CsvReader&, const std::vector<double>&)>;
  RowCsvReader(const std::string& path, const std::vector<std::string>& cols, Make make, int string_col = -1,
               FolderNotesPtr notes = {})
      : c_(path, cols, std::move(notes)), make_(std::move(make)) {
    if (string_col >= 0) c_.r.setStringColumn(static_cast<size_t>(string_col));
  }
  MeasurementPtr next() override {
    if (!c_.next()) return nullptr;
    checkTime(c_.r, c_.v[0], c_.prev, false);
    line_ = c_.r.line();
    return make_(c_.r, c_.v);
  }
  Origin origin() const override { return c_.origin(line_); }

 private:
  CsvStream c_;
  Make make_;
  long line_ = 0;
};

/// features.csv: the rows sharing a stamp make one FeatureFrame (one row of look-ahead).
class FeaturesCsvReader final : public StreamReader {
 public:
  FeaturesCsvReader(const std::string& path, FolderNotesPtr notes) : c_(path, {"t", "id", "u", "v"}, std::move(notes)) {
    advance();
  }
  MeasurementPtr next() override {
    if (!have_) return nullptr;
    const double t = c_.v[0];
    line_ = c_.r.line();
    std::vector<FeatureObservation> obs;
    while (have_ && c_.v[0] == t) {
      obs.push_back({static_cast<long>(c_.v[1]), c_.v[2], c_.v[3]});
      advance();
    }
    return std::make_shared<FeatureFrame>(t, std::move(obs));
  }
  Origin origin() const override { return c_.origin(line_); }

 private:
  void advance() {
    have_ = c_.next();
    if (!have_) return;
    const auto& v = c_.v;
    checkTime(c_.r, v[0], c_.prev, true);
    if (!(std::isfinite(v[1]) && v[1] == std::floor(v[1]) && std::abs(v[1]) < 9.0e15))
      throw c_.r.error(1, fmt::format("should be an integer feature id but is {}.", c_.r.field(1)));
    checkFinite(c_.r, v, 2, 4);
  }
  CsvStream c_;
  bool have_ = false;
  long line_ = 0;
};

/// First field of the first and last data rows of a CSV file, without reading it through.
std::pair<double, double> csvSpan(const std::string& path) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::ifstream in(path, std::ios::binary);
  if (!in) return {nan, nan};
  auto firstField = [&](const std::string& line) {
    char* end = nullptr;
    const double t = std::strtod(line.c_str(), &end);
    return end != line.c_str() && (*end == ',' || *end == '\0' || *end == '\r') ? t : nan;
  };
  auto data = [](const std::string& l) {
    const size_t i = l.find_first_not_of(" \t\r");
    return i != std::string::npos && l[i] != '#';
  };
  std::string line;
  bool header = false;
  double first = nan;
  while (std::getline(in, line)) {
    if (!data(line)) continue;
    if (!header) {
      header = true;
      continue;
    }
    first = firstField(line);
    break;
  }
  if (std::isnan(first)) return {nan, nan};
  in.clear();
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 16384);
  in.seekg(from);
  std::string tail(static_cast<size_t>(size - from), '\0');
  in.read(tail.data(), static_cast<std::streamsize>(tail.size()));
  double last = nan;
  size_t e = tail.size();
  // A last line without its end of line may be a row cut off while being written: the span ends
  // at the line before, as the reader may leave it out (CsvReader::cutOff).
  if (e > 0 && tail[e - 1] != '\n') {
    const size_t b = tail.rfind('\n');
    e = b == std::string::npos ? 0 : b;
  }
  while (e > 0) {
    const size_t b = tail.rfind('\n', e - 1);
    const size_t s0 = b == std::string::npos ? 0 : b + 1;
    const std::string l = tail.substr(s0, e - s0);
    if (data(l)) {
      last = firstField(l);
      break;
    }
    if (b == std::string::npos) break;
    e = b;
  }
  return {first, last};
}

struct StandardFile {
  const char* file;
  const std::string* type;
};
const StandardFile kStandardFiles[] = {{"dvl.csv", &mtype::kDvl},
                                       {"dvl_beams.csv", &mtype::kDvlBeams},
                                       {"pressure.csv", &mtype::kPressure},
                                       {"camera.csv", &mtype::kCamera},
                                       {"features.csv", &mtype::kFeatures}};

class DirectorySource final : public Source {
 public:
  explicit DirectorySource(const std::string& dir) : dir_(dir) {
    if (!fs::is_directory(dir)) throw InputError(dir + ": not a dataset directory.");
    meta_ = readMeta(file("meta.yaml"));
    {
      std::lock_guard<std::mutex> lk(folderMutex());
      folder_ = folderStreams();
    }
    // Which file provides each stream: a standard CSV or a registered file (dvl_a50.jsonl).
    for (const auto& sf : kStandardFiles)
      if (exists(sf.file)) provider_[*sf.type] = {sf.file, nullptr};
    for (const FolderStream& f : folder_) {
      if (!exists(f.file)) continue;
      for (const std::string& t : f.types) {
        auto it = provider_.find(t);
        if (it != provider_.end())
          throw InputError(fmt::format("{}: both {} and {} provide the '{}' stream; keep one of them.", dir_,
                                       it->second.first, f.file, t));
        provider_[t] = {f.file, &f};
      }
    }
    // Each extrinsic and intrinsic is required only when its sensor's data are present: a CSV file
    // with data rows, or any other registered file (issue 13: a sensor-agnostic meta.yaml).
    const std::vector<StreamInfo> held = streams();
    requireCalibration(
        meta_,
        [&](const std::string& type) {
          for (const StreamInfo& si : held)
            if (si.type == type) return si.format != "csv" || si.count > 0 || (si.count < 0 && !std::isnan(si.first));
          return false;
        },
        file("meta.yaml"));
  }
  std::string kind() const override { return "dataset folder"; }
  const std::string& uri() const override { return dir_; }
  const DatasetMeta& meta() const override { return meta_; }
  std::string directory() const override { return dir_; }

  std::vector<StreamInfo> streams() const override {
    std::vector<StreamInfo> out;
    auto add = [&](const std::string& type, const std::string& name, const std::string& format) {
      StreamInfo s;
      s.type = type;
      s.where = file(name);
      s.format = format;
      if (format == "csv") std::tie(s.first, s.last) = csvSpan(s.where);
      out.push_back(s);
    };
    add(kImuStream, "imu.csv", "csv");
    for (const auto& sf : kStandardFiles) {
      auto it = provider_.find(*sf.type);
      if (it != provider_.end() && !it->second.second) add(*sf.type, sf.file, "csv");
    }
    for (const auto& [type, p] : provider_)
      if (p.second) add(type, p.first, p.second->format);
    return out;
  }

  ImuReaderPtr openImu() const override { return std::make_unique<ImuCsvReader>(file("imu.csv"), notes_); }

  StreamReaderPtr openStream(const std::string& type) const override {
    auto it = provider_.find(type);
    if (it == provider_.end()) return nullptr;
    const std::string path = file(it->second.first);
    if (it->second.second)
      return it->second.second->open(path, meta_, type, [n = notes_](const std::string& w) { n->add(w); });
    if (type == mtype::kDvl)
      return std::make_unique<RowCsvReader>(path, std::vector<std::string>{"t", "vx", "vy", "vz", "valid"},
                                            [](const CsvReader& r, const std::vector<double>& v) -> MeasurementPtr {
                                              if (!(v[4] == 0.0 || v[4] == 1.0))
                                                throw r.error(4, fmt::format("should be 0 or 1 but is {}.", r.field(4)));
                                              const bool valid = v[4] == 1.0;
                                              if (valid) checkFinite(r, v, 1, 4);
                                              return std::make_shared<DvlVelocity>(v[0], Vec3(v[1], v[2], v[3]), valid);
                                            },
                                            -1, notes_);
    if (type == mtype::kDvlBeams)
      return std::make_unique<RowCsvReader>(
          path, std::vector<std::string>{"t", "r1", "r2", "r3", "r4"},
          [](const CsvReader& r, const std::vector<double>& v) -> MeasurementPtr {
            std::array<double, 4> range{};
            for (size_t i = 0; i < 4; ++i) {
              // Empty or nan: no return.  A return must be a positive finite range.
              if (std::isinf(v[i + 1]) || (std::isfinite(v[i + 1]) && v[i + 1] <= 0.0))
                throw r.error(i + 1, fmt::format("should be a positive range, empty or nan but is {}.", r.field(i + 1)));
              range[i] = v[i + 1];
            }
            return std::make_shared<DvlBeamRanges>(v[0], range);
          },
          -1, notes_);
    if (type == mtype::kPressure)
      return std::make_unique<RowCsvReader>(path, std::vector<std::string>{"t", "pressure"},
                                            [](const CsvReader& r, const std::vector<double>& v) -> MeasurementPtr {
                                              checkFinite(r, v, 1, 2);
                                              return std::make_shared<PressureReading>(v[0], v[1]);
                                            },
                                            -1, notes_);
    if (type == mtype::kCamera) {
      const std::string dir = dir_;
      return std::make_unique<RowCsvReader>(
          path, std::vector<std::string>{"t", "file"},
          [dir](const CsvReader& r, const std::vector<double>& v) -> MeasurementPtr {
            const std::string rel = r.field(1);
            if (rel.empty()) throw r.error(1, "is empty (expected an image path relative to the folder).");
            const std::string full = (fs::path(dir) / rel).string();
            return std::make_shared<CameraFrame>(v[0], rel, [full]() { return cv::imread(full, cv::IMREAD_GRAYSCALE); });
          },
          1, notes_);
    }
    if (type == mtype::kFeatures) return std::make_unique<FeaturesCsvReader>(path, notes_);
    return nullptr;
  }

  /// The cut-off last rows the readers have met so far (a run asks again after reading).
  std::vector<std::string> warnings() const override {
    std::lock_guard<std::mutex> lk(notes_->m);
    return notes_->lines;
  }

  std::vector<StampedPose> groundtruth() const override {
    return exists("groundtruth.tum") ? readTum(file("groundtruth.tum")) : std::vector<StampedPose>{};
  }
  std::function<bool(StampedPose&)> groundtruthStream() const override {
    if (!exists("groundtruth.tum")) return [](StampedPose&) { return false; };
    auto r = std::make_shared<TumReader>(file("groundtruth.tum"));
    return [r](StampedPose& p) { return r->next(p); };
  }

 private:
  std::string file(const std::string& name) const { return (fs::path(dir_) / name).string(); }
  bool exists(const std::string& name) const { return fs::is_regular_file(fs::path(dir_) / name); }
  std::string dir_;
  DatasetMeta meta_;
  FolderNotesPtr notes_ = std::make_shared<FolderNotes>();
  std::vector<FolderStream> folder_;
  std::map<std::string, std::pair<std::string, const FolderStream*>> provider_;
};

}  // namespace

void registerFolderStream(const FolderStream& f) {
  std::lock_guard<std::mutex> lk(folderMutex());
  for (auto& x : folderStreams())
    if (x.file == f.file) {
      x = f;
      return;
    }
  folderStreams().push_back(f);
}

SourcePtr directorySource(const std::string& dir) { return std::make_unique<DirectorySource>(dir); }

Dataset readDatasetDirectory(const std::string& dir, const std::vector<MeasurementReader>& extra_readers) {
  return readAll(DirectorySource(dir), extra_readers);
}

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

// ==================================================================== directory writer

void writeDatasetDirectory(const Dataset& ds, const std::string& dir) { writeDatasetDirectory(ds, dir, {}); }

void writeDatasetDirectory(const Dataset& ds, const std::string& dir, const DatasetWriteOptions& opt) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw InputError(dir + ": cannot create the dataset directory.");
  auto file = [&](const std::string& name) { return (fs::path(dir) / name).string(); };
  writeMeta(file("meta.yaml"), ds.meta);

  // Shortest round-trip formatting ("{}"): the files read back bit-exactly.
  {
    fmt::memory_buffer b;
    auto o = std::back_inserter(b);
    fmt::format_to(o, "t,wx,wy,wz,ax,ay,az\n");
    for (const ImuSample& s : ds.imu)
      fmt::format_to(o, "{},{},{},{},{},{},{}\n", s.t, s.w.x(), s.w.y(), s.w.z(), s.a.x(), s.a.y(), s.a.z());
    writeFile(file("imu.csv"), b);
  }
  auto stream = [&](const std::string& type) -> const std::vector<MeasurementPtr>* {
    auto it = ds.streams.find(type);
    return it == ds.streams.end() ? nullptr : &it->second;
  };
  if (const auto* s = stream(mtype::kDvl)) {
    fmt::memory_buffer b;
    auto o = std::back_inserter(b);
    fmt::format_to(o, "t,vx,vy,vz,valid\n");
    for (const auto& m : *s) {
      const auto& d = as<DvlVelocity>(m, "dvl.csv");
      fmt::format_to(o, "{},{},{},{},{}\n", d.t, d.v.x(), d.v.y(), d.v.z(), d.valid ? 1 : 0);
    }
    writeFile(file("dvl.csv"), b);
  }
  if (const auto* s = stream(mtype::kDvlBeams)) {
    fmt::memory_buffer b;
    auto o = std::back_inserter(b);
    fmt::format_to(o, "t,r1,r2,r3,r4\n");
    for (const auto& m : *s) {
      const auto& d = as<DvlBeamRanges>(m, "dvl_beams.csv");
      fmt::format_to(o, "{},{},{},{},{}\n", d.t, d.range[0], d.range[1], d.range[2], d.range[3]);
    }
    writeFile(file("dvl_beams.csv"), b);
  }
  if (const auto* s = stream(mtype::kPressure)) {
    fmt::memory_buffer b;
    auto o = std::back_inserter(b);
    fmt::format_to(o, "t,pressure\n");
    for (const auto& m : *s) {
      const auto& d = as<PressureReading>(m, "pressure.csv");
      fmt::format_to(o, "{},{}\n", d.t, d.pascal);
    }
    writeFile(file("pressure.csv"), b);
  }
  std::vector<const CameraFrame*> frames;
  if (const auto* s = stream(mtype::kCamera)) {
    fmt::memory_buffer b;
    auto o = std::back_inserter(b);
    fmt::format_to(o, "t,file\n");
    for (const auto& m : *s) {
      const auto& d = as<CameraFrame>(m, "camera.csv");
      if (d.path.find(',') != std::string::npos || d.path.find('\n') != std::string::npos)
        throw InputError(fmt::format("{}: image path '{}' contains a comma or newline.", file("camera.csv"), d.path));
      fmt::format_to(o, "{},{}\n", d.t, d.path);
      if (!d.path.empty()) frames.push_back(&d);
    }
    writeFile(file("camera.csv"), b);
  }
  if (const auto* s = stream(mtype::kFeatures)) {
    fmt::memory_buffer b;
    auto o = std::back_inserter(b);
    fmt::format_to(o, "t,id,u,v\n");
    for (const auto& m : *s) {
      const auto& d = as<FeatureFrame>(m, "features.csv");
      for (const FeatureObservation& f : d.observations) fmt::format_to(o, "{},{},{},{}\n", d.t, f.id, f.u, f.v);
    }
    writeFile(file("features.csv"), b);
  }
  if (!ds.groundtruth.empty()) writeTum(file("groundtruth.tum"), ds.groundtruth);

  // A standard file this dataset does not have must not survive from an earlier write into the
  // same folder (a stale camera.csv next to a new features.csv would be read as part of it).
  const std::pair<const char*, bool> standard[] = {
      {"dvl.csv", stream(mtype::kDvl) != nullptr},         {"dvl_beams.csv", stream(mtype::kDvlBeams) != nullptr},
      {"pressure.csv", stream(mtype::kPressure) != nullptr}, {"camera.csv", stream(mtype::kCamera) != nullptr},
      {"features.csv", stream(mtype::kFeatures) != nullptr}, {"groundtruth.tum", !ds.groundtruth.empty()}};
  for (const auto& [name, written] : standard)
    if (!written) fs::remove(fs::path(dir) / name, ec);

  if (opt.write_images && !frames.empty()) {
    // Frames render independently (each has its own seed), so threads do not change the output.
    std::set<fs::path> folders;
    for (const CameraFrame* f : frames) folders.insert((fs::path(dir) / f->path).parent_path());
    for (const auto& d : folders) fs::create_directories(d, ec);
    std::atomic<size_t> next{0}, done{0};
    std::mutex err_mutex;
    std::string error;
    const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, std::clamp(opt.png_compression, 0, 9)};
    auto worker = [&]() {
      while (true) {
        const size_t i = next++;
        if (i >= frames.size()) return;
        {
          std::lock_guard<std::mutex> lk(err_mutex);
          if (!error.empty()) return;
        }
        const std::string full = file(frames[i]->path);
        std::string what;
        try {
          const cv::Mat img = frames[i]->image();
          if (img.empty())
            what = full + ": the frame has no image to write.";
          else if (!cv::imwrite(full, img, png))
            what = full + ": cannot write the image.";
        } catch (const std::exception& e) {
          what = full + ": " + e.what();
        }
        if (!what.empty()) {
          std::lock_guard<std::mutex> lk(err_mutex);
          if (error.empty()) error = what;
          return;
        }
        const size_t n = ++done;
        if (opt.progress && (n % 16 == 0 || n == frames.size())) {
          std::lock_guard<std::mutex> lk(err_mutex);
          opt.progress(static_cast<double>(n) / static_cast<double>(frames.size()));
        }
      }
    };
    const int jobs = std::max(1, opt.jobs);
    std::vector<std::thread> pool;
    for (int j = 1; j < jobs; ++j) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    if (!error.empty()) throw InputError(error);
  }
}

// ==================================================================== sources

void registerDatasetScheme(const std::string& scheme, DatasetGenerator generator) {
  std::lock_guard<std::mutex> lk(registryMutex());
  registry()[scheme] = std::move(generator);
}

DatasetUri parseDatasetUri(const std::string& uri) {
  DatasetUri u;
  const size_t colon = uri.find(':');
  if (colon == std::string::npos) throw InputError(fmt::format("dataset '{}': expected scheme:what?key=value.", uri));
  u.scheme = uri.substr(0, colon);
  const std::string rest = uri.substr(colon + 1);
  const size_t q = rest.find('?');
  u.what = percentDecode(rest.substr(0, q), uri);
  if (q == std::string::npos) return u;
  const std::string query = rest.substr(q + 1);
  size_t s = 0;
  while (s <= query.size()) {
    const size_t amp = query.find('&', s);
    const std::string kv = query.substr(s, amp == std::string::npos ? std::string::npos : amp - s);
    if (!kv.empty()) {
      const size_t eq = kv.find('=');
      if (eq == std::string::npos || eq == 0)
        throw InputError(fmt::format("dataset '{}': query item '{}' should be key=value.", uri, kv));
      const std::string k = percentDecode(kv.substr(0, eq), uri), v = percentDecode(kv.substr(eq + 1), uri);
      if (!u.query.emplace(k, v).second)
        throw InputError(fmt::format("dataset '{}': query key '{}' is given twice.", uri, k));
    }
    if (amp == std::string::npos) break;
    s = amp + 1;
  }
  return u;
}

Dataset openDataset(const std::string& uri_or_dir, const std::vector<MeasurementReader>& extra_readers) {
  return readAll(*openSource(uri_or_dir), extra_readers);
}

Dataset generateDataset(const std::string& uri_or_dir) {
  const size_t colon = uri_or_dir.find(':');
  const bool scheme_like =
      colon != std::string::npos && colon >= 2 &&
      std::all_of(uri_or_dir.begin(), uri_or_dir.begin() + static_cast<long>(colon), [](char c) {
        return std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) || c == '_' ||
               c == '-' || c == '+';
      });
  if (!scheme_like) throw InputError(fmt::format("dataset '{}': no such directory.", uri_or_dir));
  const DatasetUri u = parseDatasetUri(uri_or_dir);
  DatasetGenerator gen;
  std::vector<std::string> known;
  {
    std::lock_guard<std::mutex> lk(registryMutex());
    auto it = registry().find(u.scheme);
    if (it != registry().end()) gen = it->second;
    for (const auto& [k, g] : registry()) known.push_back(k);
  }
  if (!gen)
    throw InputError(fmt::format("dataset '{}': neither a directory nor a known source scheme (known: {}).", uri_or_dir,
                                 known.empty() ? std::string("none") : fmt::format("{}", fmt::join(known, ", "))));
  Dataset ds = gen(u.what, u.query);
  ds.source = uri_or_dir;
  return ds;
}

}  // namespace dvio
