// The dataset folder as a streaming source (docs/dataset.md): meta.yaml read when the folder is
// opened, every stream file lazily, row by row.  Every input error names the file, line and field.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <tuple>

#include "dvio/camera_frame.hpp"
#include "dvio/csv.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/registry.hpp"
#include "dvio/runtime/trajectory_io.hpp"
#include "dvio/sources/folder.hpp"
#include "folder_files.hpp"

namespace dvio {

namespace fs = std::filesystem;

namespace {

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

// ------------------------------------------------------------------ one reader per standard file

StreamReaderPtr dvlReader(const std::string& path, const FolderNotesPtr& notes) {
  return std::make_unique<RowCsvReader>(
      path, std::vector<std::string>{"t", "vx", "vy", "vz", "valid"},
      [](const CsvReader& r, const std::vector<double>& v) -> MeasurementPtr {
        if (!(v[4] == 0.0 || v[4] == 1.0)) throw r.error(4, fmt::format("should be 0 or 1 but is {}.", r.field(4)));
        const bool valid = v[4] == 1.0;
        if (valid) checkFinite(r, v, 1, 4);
        return std::make_shared<DvlVelocity>(v[0], Vec3(v[1], v[2], v[3]), valid);
      },
      -1, notes);
}

StreamReaderPtr beamRangesReader(const std::string& path, const FolderNotesPtr& notes) {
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
      -1, notes);
}

StreamReaderPtr pressureReader(const std::string& path, const FolderNotesPtr& notes) {
  return std::make_unique<RowCsvReader>(
      path, std::vector<std::string>{"t", "pressure"},
      [](const CsvReader& r, const std::vector<double>& v) -> MeasurementPtr {
        checkFinite(r, v, 1, 2);
        return std::make_shared<PressureReading>(v[0], v[1]);
      },
      -1, notes);
}

/// camera.csv: image paths relative to the folder, each image read when a plugin asks for it.
StreamReaderPtr cameraReader(const std::string& dir, const std::string& path, const FolderNotesPtr& notes) {
  return std::make_unique<RowCsvReader>(
      path, std::vector<std::string>{"t", "file"},
      [dir](const CsvReader& r, const std::vector<double>& v) -> MeasurementPtr {
        const std::string rel = r.field(1);
        if (rel.empty()) throw r.error(1, "is empty (expected an image path relative to the folder).");
        const std::string full = (fs::path(dir) / rel).string();
        return std::make_shared<CameraFrame>(v[0], rel, [full]() { return cv::imread(full, cv::IMREAD_GRAYSCALE); });
      },
      1, notes);
}

class DirectorySource final : public Source {
 public:
  explicit DirectorySource(const std::string& dir) : dir_(dir) {
    if (!fs::is_directory(dir)) throw InputError(dir + ": not a dataset directory.");
    meta_ = readMeta(file("meta.yaml"));
    findProviders();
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
    for (const auto& sf : folder::kStandardFiles) {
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
    if (type == mtype::kDvl) return dvlReader(path, notes_);
    if (type == mtype::kDvlBeams) return beamRangesReader(path, notes_);
    if (type == mtype::kPressure) return pressureReader(path, notes_);
    if (type == mtype::kCamera) return cameraReader(dir_, path, notes_);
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
  /// Which file provides each stream: a standard CSV or a registered file (dvl_a50.jsonl).
  void findProviders() {
    folder_ = registryOf<FolderStream>().entries();
    for (const auto& sf : folder::kStandardFiles)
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
  }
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
  registryOf<FolderStream>().put(f, [&](const FolderStream& x) { return x.file == f.file; });
}

SourcePtr directorySource(const std::string& dir) { return std::make_unique<DirectorySource>(dir); }

SourceKind folderSourceKind() {
  SourceKind k;
  k.name = "dataset folder";
  k.probe = [](const std::string& p) {
    std::error_code ec;
    return fs::is_directory(p, ec);
  };
  k.open = [](const std::string& p, const SourceOptions&) { return directorySource(p); };
  return k;
}

Dataset readDatasetDirectory(const std::string& dir, const std::vector<MeasurementReader>& extra_readers) {
  return readAll(DirectorySource(dir), extra_readers);
}

}  // namespace dvio
