// TUM trajectory files (`t x y z qx qy qz qw`, Hamilton, IMU pose in G) and the per-pose
// covariance file used for NEES.
#pragma once

#include <Eigen/Core>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "dvio/measurement.hpp"

namespace dvio {

/// Reads a TUM file; '#' lines are comments.  Errors name the file and line.
std::vector<StampedPose> readTum(const std::string& path);
void writeTum(const std::string& path, const std::vector<StampedPose>& poses);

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

/// The TUM line of one pose (no newline), as writeTum writes it.
std::string tumLine(const StampedPose& p);
/// The covariance CSV header and one row (no newline); a non-finite entry is an error.
std::string covarianceHeader();
std::string covarianceLine(const PoseCovariance& c);

/// CSV: t,pxx,pxy,pxz,pyy,pyz,pzz,rxx,rxy,rxz,ryy,ryz,rzz (upper triangles).
std::vector<PoseCovariance> readCovarianceCsv(const std::string& path);
void writeCovarianceCsv(const std::string& path, const std::vector<PoseCovariance>& covs);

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
