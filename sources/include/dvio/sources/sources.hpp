// Recordings as streaming sources (docs/dataset.md "Sources"): EuRoC/ASL folders, Water Linked DVL
// JSON logs, ROS1 bags.  A library of the app, not of the SDK: plugins never see these formats,
// they see the streams (dvl, camera, ...) the kernel merges from any source.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dvio/runtime/source.hpp"

namespace dvio::sources {

/// Registers the EuRoC folder kind (`euroc:PATH`, or a folder holding mav0/), the bag kind
/// (PATH.bag), the dataset-folder file `dvl_a50.jsonl` and, last, the dataset folder itself (any
/// other folder) with the kernel's source registry.  A program that opens recordings by path
/// calls it once at start.
void registerRecordingSources();

/// An EuRoC/ASL folder (the folder holding mav0/, or mav0/ itself): imu0, cam0 with its Kalibr
/// sensor.yaml, ground truth from state_groundtruth_estimate0/data.csv or a TUM file beside mav0/.
SourcePtr openEuroc(const std::string& path);

/// Stamps of an ASL data.csv in ns (the first column), for tests and `dvio info`.
std::vector<std::int64_t> readAslStamps(const std::string& csv_path);

// ---- Water Linked DVL (A50/A125) JSON lines, the TCP protocol's "velocity" reports
struct JsonLogOptions {
  /// Lines that are not JSON, or not a velocity report of the protocol: error (false) or skipped
  /// and counted (true).
  bool skip_bad_lines = false;
  /// Told (one sentence, no final full stop) when the log ends in a line cut off while being
  /// written — no end of line and not a whole JSON object — which is then left out (issue 24).
  std::function<void(const std::string&)> note;
};
struct JsonLogStats {
  long reports = 0;        ///< velocity reports read
  long invalid = 0;        ///< of which velocity_valid was false
  long skipped_lines = 0;  ///< bad lines skipped (skip_bad_lines)
  long other_reports = 0;  ///< reports of other types (dead reckoning ...), ignored
};
/// Reads the `dvl` (velocity) or `dvl_beams` (ranges) stream of a log; t = (time_of_validity·1000 -
/// origin_ns) / 1e9.  `stats` (may be null) receives the counts as the stream is read.
StreamReaderPtr openWaterLinkedJson(const std::string& path, const std::string& type, std::int64_t origin_ns,
                                    const JsonLogOptions& options, JsonLogStats* stats = nullptr);

// ---- ROS1 bags
/// Opens PATH.bag with the config's `topics:` mapping (SourceOptions::topics; docs/config.md).
SourcePtr openBag(const std::string& path, const SourceOptions& options);

/// A bag's topics with the stream each feeds ("" none); empty for a source that is not a bag.
struct BagTopicInfo {
  std::string topic, type, stream;
  long count = 0;
};
std::vector<BagTopicInfo> bagTopics(const Source& src);

struct BagWriteOptions {
  std::string compression = "lz4";  ///< none, lz4 or bz2
  std::uint32_t chunk_bytes = 768 * 1024;
};
/// Writes every stream of `src` as a ROS1 bag with standard message types (sensor_msgs/Imu,
/// TwistWithCovarianceStamped, FluidPressure, Image, PoseStamped; dvio_msgs/DvlBeamRanges and
/// FeatureFrame with their definitions stored) and the meta on /dvio/meta, so that it reads back
/// without a topics: section.  Header stamps = receive times = time_origin_ns + t.
void writeBag(const Source& src, const std::string& path, const BagWriteOptions& options);

/// A bag being written message by message with types given at run time (their definition text
/// is stored in the bag): what writeBag uses, and what tests use to write a driver's messages.
class BagWriter {
 public:
  BagWriter(const std::string& path, const std::string& compression);
  ~BagWriter();
  /// Appends one serialized message (ROS1 serialization of `type`, whose full definition is
  /// `definition`) received at `receive_ns`.
  void write(const std::string& topic, const std::string& type, const std::string& definition,
             std::int64_t receive_ns, const std::vector<std::uint8_t>& data);
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Per-stream figures of `dvio info`, from reading the source through.
struct StreamSummary {
  std::string type, where, format;
  long count = 0;
  double first = 0.0, last = 0.0;
  double median_dt = 0.0;
  long gaps = 0;          ///< intervals longer than 10 median periods (at least 1 s)
  double longest_gap = 0.0;
  long out_of_order = 0;  ///< stamps not after the previous one
  long invalid = 0;       ///< DVL velocities marked invalid
};
std::vector<StreamSummary> summarize(const Source& src);

}  // namespace dvio::sources
