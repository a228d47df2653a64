// The real EuRoC fixture (../shared/data/euroc-v1-01-micro, ASL layout: see its README) turned
// into an in-memory dvio::Dataset the way a user converts it by hand (docs/dataset.md): IMU rows
// (ns -> s), camera frames loaded lazily from cam0/data/, the camera's T_BS, intrinsics and
// radial-tangential distortion from cam0/sensor.yaml, the IMU noise figures from imu0/sensor.yaml,
// ground truth from groundtruth.tum.  Nothing else is set: no DVL, no pressure.
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/camera_frame.hpp"
#include "dvio/dataset.hpp"

namespace dvio::test {

inline std::string eurocFixtureDir() { return std::string(DVIO_SOURCE_DIR) + "/../shared/data/euroc-v1-01-micro"; }
inline bool eurocFixturePresent() { return std::filesystem::is_directory(eurocFixtureDir() + "/mav0"); }

/// OpenCV-style sensor.yaml ("%YAML:1.0" first line, which yaml-cpp does not take).
inline YAML::Node loadAslYaml(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("%YAML", 0) != 0) ss << line << "\n";
  return YAML::Load(ss.str());
}

inline std::vector<std::vector<std::string>> csvRows(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<std::string> v;
    std::stringstream ls(line);
    std::string x;
    while (std::getline(ls, x, ',')) v.push_back(x);
    rows.push_back(v);
  }
  return rows;
}

/// ns stamps to s without losing the sub-microsecond part to the 1.4e9 offset.
inline double nsToSeconds(const std::string& ns) {
  const long long v = std::stoll(ns);
  return static_cast<double>(v / 1000000000LL) + static_cast<double>(v % 1000000000LL) * 1e-9;
}

inline Dataset eurocFixtureDataset(bool with_camera = true) {
  const std::string dir = eurocFixtureDir();
  Dataset ds;
  ds.source = dir + " (converted in the test)";
  DatasetMeta& m = ds.meta;
  m.name = "euroc-v1-01-micro";
  const YAML::Node imu_yaml = loadAslYaml(dir + "/mav0/imu0/sensor.yaml");
  m.imu_rate = imu_yaml["rate_hz"].as<double>();
  m.imu_noise.gyro_noise = imu_yaml["gyroscope_noise_density"].as<double>();
  m.imu_noise.gyro_walk = imu_yaml["gyroscope_random_walk"].as<double>();
  m.imu_noise.accel_noise = imu_yaml["accelerometer_noise_density"].as<double>();
  m.imu_noise.accel_walk = imu_yaml["accelerometer_random_walk"].as<double>();
  for (const auto& r : csvRows(dir + "/mav0/imu0/data.csv"))
    ds.imu.push_back({nsToSeconds(r[0]), Vec3(std::stod(r[1]), std::stod(r[2]), std::stod(r[3])),
                      Vec3(std::stod(r[4]), std::stod(r[5]), std::stod(r[6]))});
  if (with_camera) {
    const YAML::Node cam = loadAslYaml(dir + "/mav0/cam0/sensor.yaml");
    const auto T = cam["T_BS"]["data"].as<std::vector<double>>();
    Mat3 R;
    R << T[0], T[1], T[2], T[4], T[5], T[6], T[8], T[9], T[10];
    m.imu_T_cam.q = Quat(R).normalized();
    m.imu_T_cam.p = Vec3(T[3], T[7], T[11]);
    const auto intr = cam["intrinsics"].as<std::vector<double>>();
    const auto res = cam["resolution"].as<std::vector<int>>();
    const auto d = cam["distortion_coefficients"].as<std::vector<double>>();
    m.camera.width = res[0];
    m.camera.height = res[1];
    m.camera.fx = intr[0];
    m.camera.fy = intr[1];
    m.camera.cx = intr[2];
    m.camera.cy = intr[3];
    for (size_t i = 0; i < 4; ++i) m.camera.dist[i] = d[i];
    m.camera_rate = cam["rate_hz"].as<double>();
    auto& frames = ds.streams[mtype::kCamera];
    for (const auto& r : csvRows(dir + "/mav0/cam0/data.csv")) {
      const std::string file = dir + "/mav0/cam0/data/" + r[1];
      frames.push_back(std::make_shared<CameraFrame>(nsToSeconds(r[0]), "mav0/cam0/data/" + r[1],
                                                     [file] { return cv::imread(file, cv::IMREAD_GRAYSCALE); }));
    }
  }
  // groundtruth.tum: t x y z qx qy qz qw (IMU in the world, z up)
  std::ifstream g(dir + "/groundtruth.tum");
  std::string line;
  while (std::getline(g, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ls(line);
    StampedPose p;
    double qx, qy, qz, qw;
    ls >> p.t >> p.p.x() >> p.p.y() >> p.p.z() >> qx >> qy >> qz >> qw;
    p.q = Quat(qw, qx, qy, qz).normalized();
    ds.groundtruth.push_back(p);
  }
  return ds;
}

/// Ground-truth pose at t (nearest sample; the file is at 20 Hz).
inline StampedPose groundTruthAt(const Dataset& ds, double t) {
  StampedPose best;
  double bd = 1e300;
  for (const auto& p : ds.groundtruth)
    if (std::abs(p.t - t) < bd) {
      bd = std::abs(p.t - t);
      best = p;
    }
  return best;
}

}  // namespace dvio::test
