// Writing a dataset folder (docs/dataset.md): meta.yaml, one CSV file per stream and, on request,
// the camera images.  Shortest round-trip formatting ("{}"): the files read back bit-exactly.
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <thread>

#include "dvio/camera_frame.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "dvio/sources/folder.hpp"
#include "folder_files.hpp"

namespace dvio {

namespace fs = std::filesystem;

void folder::writeFile(const std::string& path, const fmt::memory_buffer& buf) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw InputError(path + ": cannot write the file.");
  const size_t n = std::fwrite(buf.data(), 1, buf.size(), f);
  const bool ok = n == buf.size() && std::fclose(f) == 0;
  if (!ok) throw InputError(path + ": writing the file failed (disk full?).");
}

namespace {

using Out = std::back_insert_iterator<fmt::memory_buffer>;

template <class T>
const T& as(const MeasurementPtr& m, const std::string& file) {
  const T* p = dynamic_cast<const T*>(m.get());
  if (!p) throw Error(fmt::format("{}: a measurement of stream '{}' has the wrong type.", file, m->type));
  return *p;
}

/// Writes `name` under `dir`: the header, then `row(out, measurement)` for each measurement of
/// type T of `stream`.
template <class T, class Row>
void writeStreamCsv(const std::string& dir, const char* name, const char* header,
                    const std::vector<MeasurementPtr>& stream, Row row) {
  fmt::memory_buffer b;
  Out o = std::back_inserter(b);
  fmt::format_to(o, "{}\n", header);
  for (const auto& m : stream) row(o, as<T>(m, name));
  folder::writeFile((fs::path(dir) / name).string(), b);
}

void writeImuCsv(const std::string& dir, const std::vector<ImuSample>& imu) {
  fmt::memory_buffer b;
  Out o = std::back_inserter(b);
  fmt::format_to(o, "t,wx,wy,wz,ax,ay,az\n");
  for (const ImuSample& s : imu)
    fmt::format_to(o, "{},{},{},{},{},{},{}\n", s.t, s.w.x(), s.w.y(), s.w.z(), s.a.x(), s.a.y(), s.a.z());
  folder::writeFile((fs::path(dir) / "imu.csv").string(), b);
}

const std::vector<MeasurementPtr>* findStream(const Dataset& ds, const std::string& type) {
  const auto it = ds.streams.find(type);
  return it == ds.streams.end() ? nullptr : &it->second;
}

/// The standard stream files of `ds`; returns the camera frames that have an image path.
std::vector<const CameraFrame*> writeStreams(const Dataset& ds, const std::string& dir) {
  if (const auto* s = findStream(ds, mtype::kDvl))
    writeStreamCsv<DvlVelocity>(dir, "dvl.csv", "t,vx,vy,vz,valid", *s, [](Out o, const DvlVelocity& d) {
      fmt::format_to(o, "{},{},{},{},{}\n", d.t, d.v.x(), d.v.y(), d.v.z(), d.valid ? 1 : 0);
    });
  if (const auto* s = findStream(ds, mtype::kDvlBeams))
    writeStreamCsv<DvlBeamRanges>(dir, "dvl_beams.csv", "t,r1,r2,r3,r4", *s, [](Out o, const DvlBeamRanges& d) {
      fmt::format_to(o, "{},{},{},{},{}\n", d.t, d.range[0], d.range[1], d.range[2], d.range[3]);
    });
  if (const auto* s = findStream(ds, mtype::kPressure))
    writeStreamCsv<PressureReading>(dir, "pressure.csv", "t,pressure", *s,
                                    [](Out o, const PressureReading& d) { fmt::format_to(o, "{},{}\n", d.t, d.pascal); });
  std::vector<const CameraFrame*> frames;
  const std::string camera_csv = (fs::path(dir) / "camera.csv").string();
  if (const auto* s = findStream(ds, mtype::kCamera))
    writeStreamCsv<CameraFrame>(dir, "camera.csv", "t,file", *s, [&](Out o, const CameraFrame& d) {
      if (d.path.find(',') != std::string::npos || d.path.find('\n') != std::string::npos)
        throw InputError(fmt::format("{}: image path '{}' contains a comma or newline.", camera_csv, d.path));
      fmt::format_to(o, "{},{}\n", d.t, d.path);
      if (!d.path.empty()) frames.push_back(&d);
    });
  if (const auto* s = findStream(ds, mtype::kFeatures))
    writeStreamCsv<FeatureFrame>(dir, "features.csv", "t,id,u,v", *s, [](Out o, const FeatureFrame& d) {
      for (const FeatureObservation& f : d.observations) fmt::format_to(o, "{},{},{},{}\n", d.t, f.id, f.u, f.v);
    });
  return frames;
}

/// A standard file this dataset does not have must not survive from an earlier write into the
/// same folder (a stale camera.csv next to a new features.csv would be read as part of it).
void removeStaleFiles(const Dataset& ds, const std::string& dir) {
  std::error_code ec;
  for (const auto& sf : folder::kStandardFiles)
    if (!findStream(ds, *sf.type)) fs::remove(fs::path(dir) / sf.file, ec);
  if (ds.groundtruth.empty()) fs::remove(fs::path(dir) / "groundtruth.tum", ec);
}

/// Renders and saves the frames' images as PNG at dir/path, on `opt.jobs` threads.  Frames render
/// independently (each has its own seed), so threads do not change the output.
void writeImages(const std::vector<const CameraFrame*>& frames, const std::string& dir, const DatasetWriteOptions& opt) {
  std::error_code ec;
  std::set<fs::path> folders;
  for (const CameraFrame* f : frames) folders.insert((fs::path(dir) / f->path).parent_path());
  for (const auto& d : folders) fs::create_directories(d, ec);
  std::atomic<size_t> next{0}, done{0};
  std::mutex err_mutex;
  std::string error;
  const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, std::clamp(opt.png_compression, 0, 9)};
  auto failed = [&] {
    std::lock_guard<std::mutex> lk(err_mutex);
    return !error.empty();
  };
  auto saveOne = [&](const CameraFrame& f) -> std::string {
    const std::string full = (fs::path(dir) / f.path).string();
    try {
      const cv::Mat img = f.image();
      if (img.empty()) return full + ": the frame has no image to write.";
      if (!cv::imwrite(full, img, png)) return full + ": cannot write the image.";
    } catch (const std::exception& e) {
      return full + ": " + e.what();
    }
    return {};
  };
  auto worker = [&]() {
    for (size_t i = next++; i < frames.size() && !failed(); i = next++) {
      const std::string what = saveOne(*frames[i]);
      std::lock_guard<std::mutex> lk(err_mutex);
      if (!what.empty()) {
        if (error.empty()) error = what;
        return;
      }
      const size_t n = ++done;
      if (opt.progress && (n % 16 == 0 || n == frames.size()))
        opt.progress(static_cast<double>(n) / static_cast<double>(frames.size()));
    }
  };
  std::vector<std::thread> pool;
  for (int j = 1; j < std::max(1, opt.jobs); ++j) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (!error.empty()) throw InputError(error);
}

}  // namespace

void writeDatasetDirectory(const Dataset& ds, const std::string& dir) { writeDatasetDirectory(ds, dir, {}); }

void writeDatasetDirectory(const Dataset& ds, const std::string& dir, const DatasetWriteOptions& opt) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw InputError(dir + ": cannot create the dataset directory.");
  writeMeta((fs::path(dir) / "meta.yaml").string(), ds.meta);
  writeImuCsv(dir, ds.imu);
  const std::vector<const CameraFrame*> frames = writeStreams(ds, dir);
  if (!ds.groundtruth.empty()) writeTum((fs::path(dir) / "groundtruth.tum").string(), ds.groundtruth);
  removeStaleFiles(ds, dir);
  if (opt.write_images && !frames.empty()) writeImages(frames, dir, opt);
}

}  // namespace dvio
