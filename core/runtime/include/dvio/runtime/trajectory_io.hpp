// TUM trajectory files (`t x y z qx qy qz qw`, Hamilton, IMU pose in G) and the per-pose
// covariance file used for NEES.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "dvio/measurement.hpp"

namespace dvio {

// ---- the recording's clock (issue 23)
// Internally a time is a double t in seconds after the source's DatasetMeta::time_origin_ns (0 for
// a folder whose stamps are plain seconds), so that a 1.4e9 s epoch does not eat the double's
// precision.  Output files carry the recording's own stamp, origin + t, written from integer ns
// (the double sum would round to ~0.2 µs): evo and the recording's ground truth pair with it directly.

/// t (s after the origin) in whole ns: round(t·1e9).
std::int64_t secondsToNs(double t);
/// The stamp origin_ns + round(t·1e9) as seconds with 9 fraction digits ("1403715273.262142976").
std::string formatStamp(std::int64_t origin_ns, double t);
/// A stamp's text as whole ns, exactly for plain decimals ("-12.5", "1403715273.262142976"; digits
/// past the 9th are rounded); other number forms ("1.4e9") through strtod.  False if not a number.
bool parseStampNs(const std::string& text, std::int64_t& ns);
/// ns - origin_ns in seconds, the nearest double even when the difference exceeds 2^53 ns.
double nsToSeconds(std::int64_t ns, std::int64_t origin_ns);

/// Reads a TUM file; '#' lines are comments.  Errors name the file and line.  Times are the
/// file's stamps less `origin_ns`, the subtraction made in integer ns.
std::vector<StampedPose> readTum(const std::string& path, std::int64_t origin_ns = 0);
/// Writes poses whose t is after `origin_ns` with the stamps origin_ns + t (formatStamp).
void writeTum(const std::string& path, const std::vector<StampedPose>& poses, std::int64_t origin_ns = 0);

/// Marginal pose covariance at one output time: position block (G frame, m^2) and orientation
/// block (error θ of R = R̂ Exp(θ), IMU frame, rad^2).
struct PoseCovariance {
  double t = 0.0;
  Eigen::Matrix3d P_pos = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d P_rot = Eigen::Matrix3d::Zero();
};

/// An output file written as the run goes and finished atomically (issue 17): lines go to
/// `PATH.partial`, which `finish()` flushes, closes and renames to PATH.  Every write is checked;
/// a failed one throws InputError "PATH: cannot write the WHAT (OS reason)." (exit 1).  A run that
/// fails or is interrupted before `finish()` leaves `PATH.partial`, never a truncated PATH.  A path
/// that exists and is not a regular file (/dev/stdout, /dev/full, a FIFO) is written directly.
class StreamedFile {
 public:
  StreamedFile() = default;
  /// Opens the temporary file (so that an unwritable path fails before the run starts).
  StreamedFile(std::string path, std::string what);
  StreamedFile(StreamedFile&& o) noexcept;
  StreamedFile& operator=(StreamedFile&& o) noexcept;
  StreamedFile(const StreamedFile&) = delete;
  StreamedFile& operator=(const StreamedFile&) = delete;
  /// Closes without renaming: the partial file stays when it holds data lines, else it is removed.
  ~StreamedFile();

  bool isOpen() const { return f_ != nullptr; }
  const std::string& path() const { return path_; }
  /// Where the lines go until finish(): PATH.partial (or PATH itself for a non-regular file).
  const std::string& writingPath() const { return tmp_; }
  /// Appends one line (without its newline); `data`: a data row (counted), not a header.
  void line(const std::string& text, bool data = true);
  size_t dataLines() const { return lines_; }
  /// Flushes, closes and renames to the final path; throws on any failure.
  void finish();
  /// Closes without renaming (after a failure); returns the partial file's path, or "" when
  /// nothing was written (then the partial file is removed).
  std::string abandon();

 private:
  [[noreturn]] void fail(const std::string& op, int err);
  std::string path_, tmp_, what_;
  FILE* f_ = nullptr;
  bool direct_ = false;
  size_t lines_ = 0;
};

/// The TUM line of one pose (no newline), as writeTum writes it, stamped origin_ns + p.t.
std::string tumLine(const StampedPose& p, std::int64_t origin_ns = 0);
/// The covariance CSV header and one row (no newline), stamped origin_ns + c.t; a non-finite
/// entry is an error.
std::string covarianceHeader();
std::string covarianceLine(const PoseCovariance& c, std::int64_t origin_ns = 0);

/// CSV: t,pxx,pxy,pxz,pyy,pyz,pzz,rxx,rxy,rxz,ryy,ryz,rzz (upper triangles); t less origin_ns as
/// in readTum.
std::vector<PoseCovariance> readCovarianceCsv(const std::string& path, std::int64_t origin_ns = 0);
void writeCovarianceCsv(const std::string& path, const std::vector<PoseCovariance>& covs, std::int64_t origin_ns = 0);

/// A TUM file read one pose at a time, by readTum's rules (comments, 8 numbers, a unit quaternion,
/// increasing stamps; errors name the file and line): the ground truth of a long run streamed
/// (issue 24).  next() gives false at the end.
class TumReader {
 public:
  explicit TumReader(const std::string& path);
  ~TumReader();
  TumReader(const TumReader&) = delete;
  TumReader& operator=(const TumReader&) = delete;
  bool next(StampedPose& p);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dvio
