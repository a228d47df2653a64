// Streaming sources (docs/dataset.md "Sources"): a recording the kernel reads stream by stream, in
// time order, without holding it in memory.  A dataset folder, the `synthetic:` scheme, an EuRoC/ASL
// folder and a ROS1 bag are all sources; the kernel merges one StreamReader per subscription
// (bounded look-ahead) and answers IMU queries from a bounded ImuBuffer.
#pragma once

#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dvio/dataset.hpp"
#include "dvio/kernel.hpp"
#include "dvio/runtime/config.hpp"

namespace dvio {

/// Name of the IMU stream in StreamInfo lists (the IMU is not a dispatched measurement).
inline const std::string kImuStream = "imu";

/// The IMU stream of a source, read lazily in time order.
class ImuReader {
 public:
  virtual ~ImuReader() = default;
  /// Next sample into `s`; false at the end.  Bad input: InputError naming file and line.
  virtual bool next(ImuSample& s) = 0;
  /// Origin of the sample the last next() returned.
  virtual Origin origin() const { return {}; }
};
using ImuReaderPtr = std::unique_ptr<ImuReader>;

/// What a source holds, per stream, known without reading the stream through (file headers, the
/// first and last rows, a bag's index).  Unknown figures are -1 / NaN.
struct StreamInfo {
  std::string type;         ///< stream name: "imu", "dvl", "camera", ...
  std::string where;        ///< the file or topic it comes from
  std::string format;       ///< "csv", a ROS message type, "jsonl", "memory" ...
  long count = -1;          ///< measurements (-1: unknown without reading)
  double first = std::numeric_limits<double>::quiet_NaN();  ///< first stamp (s)
  double last = std::numeric_limits<double>::quiet_NaN();   ///< last stamp (s)
};

class Source {
 public:
  virtual ~Source() = default;
  /// The path or URI it was opened from.
  virtual const std::string& uri() const = 0;
  /// What kind of source it is, for messages and `dvio info` ("dataset folder", "ROS1 bag", ...).
  virtual std::string kind() const = 0;
  virtual const DatasetMeta& meta() const = 0;
  /// Folder where plugin-defined files (MeasurementReader::file) are looked for ("" none).
  virtual std::string directory() const { return {}; }
  /// The streams it holds, the IMU first.
  virtual std::vector<StreamInfo> streams() const = 0;
  /// Opens the IMU stream from its start (each call an independent reader).
  virtual ImuReaderPtr openImu() const = 0;
  /// Opens stream `type` from its start, or nullptr when the source does not carry it.
  virtual StreamReaderPtr openStream(const std::string& type) const = 0;
  /// Ground truth (IMU pose in G), read on demand; empty when the source has none.
  virtual std::vector<StampedPose> groundtruth() const = 0;
  /// The ground truth as a stream: each call of the function gives the next pose (false at the
  /// end), so that `dvio run`'s evaluation holds no more of it than the poses need (issue 24).
  /// The function does not depend on the source staying open.  The default reads groundtruth()
  /// whole; the dataset folder reads its groundtruth.tum line by line.
  virtual std::function<bool(StampedPose&)> groundtruthStream() const;
  /// What the source had to leave out of a damaged recording, known when it was opened (a bag
  /// read without its index up to its last complete chunk: the span read and the bytes lost;
  /// messages dropped, with their count): one sentence each, without the final full stop.  `dvio
  /// run` and `dvio info` print them as warnings, and `dvio run --strict` refuses such a source.
  virtual std::vector<std::string> warnings() const { return {}; }

  bool has(const std::string& type) const;
  /// The StreamInfo of `type` (none when the source does not hold it).
  std::optional<StreamInfo> info(const std::string& type) const;
};
using SourcePtr = std::unique_ptr<Source>;

/// A Dataset in memory as a source (the simulator's output, tests).
SourcePtr memorySource(std::shared_ptr<const Dataset> ds);

/// Options a source may need beyond its path: the run config's `topics:` section (bags).
struct SourceOptions {
  const ConfigNode* topics = nullptr;
  /// A run needs the rig description (extrinsics, noise); `dvio info` and `convert` do not.
  bool need_meta = true;
};

/// A kind of source: every recording format (the dataset folder, EuRoC folders, ROS1 bags; in
/// sources/) and every in-process generator (`synthetic:`, registerDatasetScheme) registers how to
/// recognise and open it in this one registry.  `scheme` (optional) is the URI scheme that names
/// it (`euroc:PATH`, `synthetic:icewater?seed=1`); `probe` (optional) says whether it takes an
/// existing path (a `.bag` file, a folder holding `mav0/`), asked in the order of registration.
struct SourceKind {
  std::string name;    ///< e.g. "ROS1 bag", "EuRoC/ASL folder"
  std::string scheme;  ///< URI scheme that forces this kind, "" none
  std::function<bool(const std::string& path)> probe;
  /// Opens the path (or, for a scheme, the URI's part after `scheme:`).
  std::function<SourcePtr(const std::string& path, const SourceOptions& options)> open;
};
/// Adds `kind`, or replaces the kind of the same name in its place.
void registerSourceKind(const SourceKind& kind);

/// The URI scheme of `uri_or_path`, "" when it has none.  A scheme is the text before the first
/// ':' when that is at least two characters, starts with a lower-case letter and holds only
/// lower-case letters, digits, '+', '-' and '_'.  So a drive letter (`C:\data`, `C:/data`), a path
/// with a '/', '\\' or '.' before its ':' (`runs/a:b`, `./x:y`, `log.v2:3`) and an upper-case
/// name are paths, not schemes.
std::string uriScheme(const std::string& uri_or_path);

/// Opens a source by the one rule (docs/dataset.md "Sources"): a registered scheme names its kind
/// whatever follows; else an existing path is opened by the first kind whose probe takes it; else
/// the error says there is no such file or directory (or, for a scheme no kind registered, lists
/// the known schemes).
SourcePtr openSource(const std::string& uri_or_path, const SourceOptions& options = {});

/// Reads every stream of `src` (and of `extra_readers` from its folder) into memory.
Dataset readAll(const Source& src, const std::vector<MeasurementReader>& extra_readers = {});

/// Opens a plugin-defined stream: from the source when it carries `reader.type`, else from
/// `reader.file` in the source's folder.  nullptr when neither has it and the reader is optional;
/// InputError (naming the file and stream) when it is required.
StreamReaderPtr openPluginStream(const Source& src, const MeasurementReader& reader);

/// The IMU samples of a run in a bounded window: read ahead on demand (fill), released behind the
/// filter (release).  Indices are into samples(), which stays contiguous for the propagator.
class ImuBuffer {
 public:
  ImuBuffer(ImuReaderPtr reader, double history_s);
  /// Reads until the buffer holds a sample at or after t, or the stream ends.
  void fill(double t);
  /// Reads the rest of the stream (for the end of a run: the tail after the last measurement).
  void fillToEnd() { fill(std::numeric_limits<double>::infinity()); }
  /// True when samples at or after t exist (reads ahead as needed).
  bool covers(double t) {
    fill(t);
    return !buf_.empty() && buf_.back().t >= t;
  }
  /// Sample with absolute index i (0 = the stream's first), reading ahead as needed; false past
  /// the end.  i must not be before the window (released samples are gone).
  bool get(size_t i, ImuSample& s);
  /// Drops samples older than t - history (keeping one at or before that), in batches so that
  /// the cost is amortized.  Returns how many samples left the front of samples().
  size_t release(double t);
  const std::vector<ImuSample>& samples() const { return buf_; }
  bool exhausted() const { return done_; }
  /// The last sample read so far (NaN before the first).
  double lastTime() const { return buf_.empty() ? std::numeric_limits<double>::quiet_NaN() : buf_.back().t; }
  size_t base() const { return base_; }  ///< absolute index of samples()[0]
  size_t readCount() const { return base_ + buf_.size(); }
  Origin lastOrigin() const { return reader_ ? reader_->origin() : Origin{}; }

 private:
  bool readOne();
  ImuReaderPtr reader_;
  double history_;
  std::vector<ImuSample> buf_;
  size_t base_ = 0;
  bool done_ = false;
};

/// An ImuReader over a vector in memory (tests, FilterCore::setImu).
ImuReaderPtr vectorImuReader(const std::vector<ImuSample>* v, std::shared_ptr<const void> keep = {});

}  // namespace dvio
