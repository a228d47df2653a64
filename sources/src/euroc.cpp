// EuRoC / ASL folders (Burri et al., IJRR 2016; docs/dataset.md "EuRoC / ASL folders"): mav0/imu0 and
// mav0/cam0 with their Kalibr-style sensor.yaml, ground truth from state_groundtruth_estimate0.
// Stamps are ns since 1970; they become t = (ns - time_origin_ns) / 1e9 with the origin at the first
// IMU sample, so they stay exact to the nanosecond (DatasetMeta::time_origin_ns).
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "dvio/camera_frame.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "dvio/sources/sources.hpp"
#include "source_util.hpp"

namespace dvio::sources {

namespace fs = std::filesystem;

namespace {

/// One ASL CSV file read line by line: `#` lines are the header and comments; the first field is
/// an integer ns stamp, the others numbers or (for cam0) a file name.
class AslCsv {
 public:
  AslCsv(const std::string& path, std::vector<std::string> fields, size_t numeric)
      : file_(std::make_shared<const std::string>(path)), in_(path), fields_(std::move(fields)), numeric_(numeric) {
    if (!in_) throw InputError(path + ": cannot open the file.");
  }
  /// Next row; false at the end.  `ns` is the stamp, `v` the numeric fields after it.
  bool next(std::int64_t& ns, std::vector<double>& v, std::string* text = nullptr) {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_;
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      if (line.empty() || line[0] == '#') continue;
      std::vector<std::string> f = splitCsv(line);
      if (f.size() < fields_.size())
        throw InputError(fmt::format("{}:{}: expected {} fields ({}) but found {}.", *file_, line_, fields_.size(),
                                     fmt::join(fields_, ", "), f.size()));
      ns = parseNs(f[0], fields_[0]);
      if (have_prev_ && ns <= prev_)
        throw InputError(fmt::format("{}:{}: field '{}' must increase ({} after {}).", *file_, line_, fields_[0], ns, prev_));
      prev_ = ns;
      have_prev_ = true;
      v.resize(numeric_);
      for (size_t i = 0; i < numeric_; ++i) v[i] = parseNumber(f[i + 1], fields_[i + 1]);
      if (text) *text = f.size() > numeric_ + 1 ? f[numeric_ + 1] : std::string();
      return true;
    }
    return false;
  }
  Origin origin() const { return Origin{file_, line_}; }
  const std::string& path() const { return *file_; }

 private:
  std::int64_t parseNs(const std::string& s, const std::string& field) const {
    char* end = nullptr;
    errno = 0;
    const long long x = std::strtoll(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0' || errno == ERANGE)
      throw InputError(fmt::format("{}:{}: field '{}' should be an integer stamp in ns but is '{}'.", *file_, line_, field, s));
    return x;
  }
  double parseNumber(const std::string& s, const std::string& field) const {
    char* end = nullptr;
    const double x = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(x))
      throw InputError(fmt::format("{}:{}: field '{}' should be a finite number but is '{}'.", *file_, line_, field, s));
    return x;
  }
  std::shared_ptr<const std::string> file_;
  std::ifstream in_;
  std::vector<std::string> fields_;
  size_t numeric_;
  long line_ = 0;
  std::int64_t prev_ = 0;
  bool have_prev_ = false;
};

double toSeconds(std::int64_t ns, std::int64_t origin) { return static_cast<double>(ns - origin) / 1e9; }

class AslImuReader final : public ImuReader {
 public:
  AslImuReader(const std::string& path, std::int64_t origin)
      : csv_(path, {"timestamp", "w_x", "w_y", "w_z", "a_x", "a_y", "a_z"}, 6), origin_(origin) {}
  bool next(ImuSample& s) override {
    std::int64_t ns = 0;
    if (!csv_.next(ns, v_)) return false;
    s.t = toSeconds(ns, origin_);
    s.w = Vec3(v_[0], v_[1], v_[2]);
    s.a = Vec3(v_[3], v_[4], v_[5]);
    return true;
  }
  Origin origin() const override { return csv_.origin(); }

 private:
  AslCsv csv_;
  std::int64_t origin_;
  std::vector<double> v_;
};

class AslCameraReader final : public StreamReader {
 public:
  AslCameraReader(const std::string& path, const std::string& image_dir, std::int64_t origin)
      : csv_(path, {"timestamp", "filename"}, 0), dir_(image_dir), origin_(origin) {}
  MeasurementPtr next() override {
    std::int64_t ns = 0;
    std::string name;
    if (!csv_.next(ns, v_, &name)) return nullptr;
    if (name.empty())
      throw InputError(fmt::format("{}: field 'filename' is empty (expected an image in {}).", csv_.origin().str(), dir_));
    const std::string full = (fs::path(dir_) / name).string();
    return std::make_shared<CameraFrame>(toSeconds(ns, origin_), full,
                                         [full]() { return cv::imread(full, cv::IMREAD_GRAYSCALE); });
  }
  Origin origin() const override { return csv_.origin(); }

 private:
  AslCsv csv_;
  std::string dir_;
  std::int64_t origin_;
  std::vector<double> v_;
};

/// Kalibr / ASL sensor.yaml (OpenCV's "%YAML:1.0" header, which yaml-cpp does not take).
YAML::Node loadKalibrYaml(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the sensor description.");
  std::stringstream ss;
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (first && line.rfind("%YAML", 0) == 0) line = "#" + line;  // same line numbers
    first = false;
    ss << line << "\n";
  }
  try {
    return YAML::Load(ss.str());
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("{}:{}: not valid YAML: {}.", path, e.mark.line + 1, e.msg));
  }
}

std::string where(const std::string& file, const YAML::Node& n) {
  return n.Mark().is_null() ? file : fmt::format("{}:{}", file, n.Mark().line + 1);
}

std::vector<double> numbers(const YAML::Node& root, const std::string& file, const std::string& key, size_t n) {
  const YAML::Node v = root[key];
  if (!v) throw InputError(fmt::format("{}: required key '{}' is missing.", file, key));
  std::vector<double> out;
  if (v.IsSequence())
    for (const auto& x : v) {
      try {
        out.push_back(x.as<double>());
      } catch (const YAML::Exception&) {
        throw InputError(fmt::format("{}: key '{}' should hold numbers.", where(file, x), key));
      }
    }
  if (out.size() != n)
    throw InputError(fmt::format("{}: key '{}' should be a list of {} numbers.", where(file, v), key, n));
  return out;
}

double number(const YAML::Node& root, const std::string& file, const std::string& key, double def, bool required) {
  const YAML::Node v = root[key];
  if (!v) {
    if (required) throw InputError(fmt::format("{}: required key '{}' is missing.", file, key));
    return def;
  }
  try {
    const double x = v.as<double>();
    if (std::isfinite(x)) return x;
  } catch (const YAML::Exception&) {
  }
  throw InputError(fmt::format("{}: key '{}' should be a finite number.", where(file, v), key));
}

/// T_BS (sensor in body) as a 4x4 row-major matrix of `data`.
Extrinsic readTBS(const YAML::Node& root, const std::string& file) {
  const YAML::Node t = root["T_BS"];
  if (!t) throw InputError(fmt::format("{}: required key 'T_BS' is missing.", file));
  const std::vector<double> d = numbers(t, file, "data", 16);
  Mat3 R;
  R << d[0], d[1], d[2], d[4], d[5], d[6], d[8], d[9], d[10];
  if (!((R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-4) || R.determinant() < 0.0)
    throw InputError(fmt::format("{}: 'T_BS' does not hold a rotation (R^T R is not the identity).", where(file, t)));
  Extrinsic e;
  // Orthonormalize the printed 12-digit matrix so that the quaternion is unit.
  e.q = Quat(R).normalized();
  e.p = Vec3(d[3], d[7], d[11]);
  return e;
}

Extrinsic compose(const Extrinsic& a, const Extrinsic& b) {  // a_T_b ∘ b_T_c
  Extrinsic e;
  e.q = (a.q * b.q).normalized();
  e.p = a.p + a.q * b.p;
  return e;
}
Extrinsic inverse(const Extrinsic& a) {
  Extrinsic e;
  e.q = a.q.conjugate();
  e.p = -(e.q * a.p);
  return e;
}

std::int64_t firstStamp(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == '\r') continue;
    return std::strtoll(line.c_str(), nullptr, 10);
  }
  throw InputError(path + ": the file has no data rows.");
}

class EurocSource final : public Source {
 public:
  explicit EurocSource(const std::string& path) : uri_(path) {
    fs::path p(path);
    if (fs::is_directory(p / "mav0")) {
      root_ = p.string();
      mav0_ = (p / "mav0").string();
    } else if (p.filename() == "mav0" || fs::is_directory(p / "imu0")) {
      mav0_ = p.string();
      root_ = p.parent_path().string();
    } else {
      throw InputError(fmt::format("{}: not an EuRoC/ASL folder (expected mav0/ with imu0/ inside).", path));
    }
    imu_csv_ = (fs::path(mav0_) / "imu0" / "data.csv").string();
    if (!fs::is_regular_file(imu_csv_)) throw InputError(imu_csv_ + ": the IMU file is missing (mav0/imu0/data.csv).");
    origin_ = firstStamp(imu_csv_);
    meta_.name = fs::path(root_).filename().string();
    meta_.time_origin_ns = origin_;
    readImuYaml();
    const fs::path cam = fs::path(mav0_) / "cam0";
    has_cam_ = fs::is_regular_file(cam / "data.csv");
    if (has_cam_) readCameraYaml((cam / "sensor.yaml").string());
    gt_csv_ = (fs::path(mav0_) / "state_groundtruth_estimate0" / "data.csv").string();
    gt_tum_ = (fs::path(root_) / "groundtruth.tum").string();
  }

  std::string kind() const override { return "EuRoC/ASL folder"; }
  const std::string& uri() const override { return uri_; }
  const DatasetMeta& meta() const override { return meta_; }
  std::string directory() const override { return root_; }

  std::vector<StreamInfo> streams() const override {
    std::vector<StreamInfo> out;
    auto add = [&](const std::string& type, const std::string& file) {
      StreamInfo s;
      s.type = type;
      s.where = file;
      s.format = "ASL csv (ns)";
      const auto [a, b] = csvFirstLastNs(file);
      if (a) s.first = toSeconds(*a, origin_);
      if (b) s.last = toSeconds(*b, origin_);
      out.push_back(s);
    };
    add(kImuStream, imu_csv_);
    if (has_cam_) add(mtype::kCamera, (fs::path(mav0_) / "cam0" / "data.csv").string());
    return out;
  }

  ImuReaderPtr openImu() const override { return std::make_unique<AslImuReader>(imu_csv_, origin_); }

  StreamReaderPtr openStream(const std::string& type) const override {
    if (type != mtype::kCamera || !has_cam_) return nullptr;
    const fs::path cam = fs::path(mav0_) / "cam0";
    return std::make_unique<AslCameraReader>((cam / "data.csv").string(), (cam / "data").string(), origin_);
  }

  std::vector<StampedPose> groundtruth() const override {
    std::vector<StampedPose> out;
    if (fs::is_regular_file(gt_csv_)) {
      AslCsv csv(gt_csv_, {"timestamp", "p_x", "p_y", "p_z", "q_w", "q_x", "q_y", "q_z"}, 7);
      std::int64_t ns = 0;
      std::vector<double> v;
      while (csv.next(ns, v)) {
        StampedPose p;
        p.t = toSeconds(ns, origin_);
        p.p = Vec3(v[0], v[1], v[2]);
        const Quat q(v[3], v[4], v[5], v[6]);
        if (std::abs(q.norm() - 1.0) > 1e-2)
          throw InputError(fmt::format("{}: the quaternion (q_w, q_x, q_y, q_z) is not unit (norm {}).", csv.origin().str(),
                                       q.norm()));
        p.q = q.normalized();
        out.push_back(p);
      }
      return out;
    }
    if (fs::is_regular_file(gt_tum_)) {
      out = readTum(gt_tum_, origin_);  // seconds since 1970, rebased in integer ns
    }
    return out;
  }

 private:
  void readImuYaml() {
    const std::string f = (fs::path(mav0_) / "imu0" / "sensor.yaml").string();
    if (!fs::is_regular_file(f)) {
      imu_T_B_ = Extrinsic{};
      return;  // meta defaults; the config's imu: section can give the noise
    }
    const YAML::Node y = loadKalibrYaml(f);
    meta_.imu_rate = number(y, f, "rate_hz", meta_.imu_rate, false);
    meta_.imu_noise.gyro_noise = number(y, f, "gyroscope_noise_density", meta_.imu_noise.gyro_noise, false);
    meta_.imu_noise.gyro_walk = number(y, f, "gyroscope_random_walk", meta_.imu_noise.gyro_walk, false);
    meta_.imu_noise.accel_noise = number(y, f, "accelerometer_noise_density", meta_.imu_noise.accel_noise, false);
    meta_.imu_noise.accel_walk = number(y, f, "accelerometer_random_walk", meta_.imu_noise.accel_walk, false);
    imu_T_B_ = y["T_BS"] ? inverse(readTBS(y, f)) : Extrinsic{};
  }

  void readCameraYaml(const std::string& f) {
    if (!fs::is_regular_file(f)) throw InputError(f + ": the camera description is missing (cam0/sensor.yaml).");
    const YAML::Node y = loadKalibrYaml(f);
    const YAML::Node model = y["camera_model"];
    if (model && model.as<std::string>("") != "pinhole")
      throw InputError(fmt::format("{}: camera_model '{}' is not supported (pinhole is).", where(f, model),
                                   model.as<std::string>("")));
    const std::vector<double> res = numbers(y, f, "resolution", 2);
    const std::vector<double> in = numbers(y, f, "intrinsics", 4);
    auto& c = meta_.camera;
    c.width = static_cast<int>(res[0]);
    c.height = static_cast<int>(res[1]);
    c.fx = in[0];
    c.fy = in[1];
    c.cx = in[2];
    c.cy = in[3];
    const YAML::Node dm = y["distortion_model"];
    const std::string dist = dm ? dm.as<std::string>("") : std::string("radial-tangential");
    // Kalibr's names (camera_model pinhole): radial-tangential / radtan and equidistant, each with
    // four coefficients; "none" is an undistorted pinhole (radtan with zeros).
    if (dist == "none") {
      c.model = DistortionModel::Radtan;
    } else if (const std::optional<DistortionModel> m = cameraModelFromKalibr(dist)) {
      c.model = *m;
      const std::vector<double> d = numbers(y, f, "distortion_coefficients", 4);
      for (size_t i = 0; i < 4; ++i) c.dist[i] = d[i];
    } else {
      throw InputError(fmt::format("{}: distortion_model '{}' is not one of radial-tangential, radtan, equidistant, "
                                   "none.",
                                   where(f, dm), dist));
    }
    meta_.camera_rate = number(y, f, "rate_hz", meta_.camera_rate, false);
    meta_.imu_T_cam = compose(imu_T_B_, readTBS(y, f));
  }

  std::string uri_, root_, mav0_, imu_csv_, gt_csv_, gt_tum_;
  std::int64_t origin_ = 0;
  DatasetMeta meta_;
  Extrinsic imu_T_B_;
  bool has_cam_ = false;
};

}  // namespace

SourcePtr openEuroc(const std::string& path) { return std::make_unique<EurocSource>(path); }

std::vector<std::int64_t> readAslStamps(const std::string& csv_path) {
  std::vector<std::int64_t> out;
  std::ifstream in(csv_path);
  if (!in) throw InputError(csv_path + ": cannot open the file.");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == '\r') continue;
    out.push_back(std::strtoll(line.c_str(), nullptr, 10));
  }
  return out;
}

bool isEurocFolder(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(fs::path(path) / "mav0" / "imu0", ec) ||
         (fs::path(path).filename() == "mav0" && fs::is_directory(fs::path(path) / "imu0", ec));
}

}  // namespace dvio::sources
