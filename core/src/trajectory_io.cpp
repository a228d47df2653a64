#include "dvio/runtime/trajectory_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

#include "dvio/csv.hpp"
#include "dvio/error.hpp"

namespace dvio {

std::int64_t secondsToNs(double t) { return std::llround(t * 1e9); }

std::string formatStamp(std::int64_t origin_ns, double t) {
  const std::int64_t ns = origin_ns + secondsToNs(t);
  // Integer division truncates towards zero: split the magnitude so "-0.5 s" reads "-0.500000000".
  const std::uint64_t mag = ns < 0 ? 0 - static_cast<std::uint64_t>(ns) : static_cast<std::uint64_t>(ns);
  return fmt::format("{}{}.{:09d}", ns < 0 ? "-" : "", mag / 1000000000u, mag % 1000000000u);
}

bool parseStampNs(const std::string& text, std::int64_t& ns) {
  size_t i = 0;
  const bool neg = !text.empty() && text[0] == '-';
  if (!text.empty() && (text[0] == '-' || text[0] == '+')) i = 1;
  std::int64_t whole = 0, frac = 0;
  int whole_digits = 0, frac_digits = 0;
  bool round_up = false;
  for (; i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])); ++i, ++whole_digits)
    if (whole_digits < 11) whole = whole * 10 + (text[i] - '0');  // more digits: refused below
  if (i < text.size() && text[i] == '.') {
    for (++i; i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])); ++i) {
      if (frac_digits < 9) {
        frac = frac * 10 + (text[i] - '0');
        ++frac_digits;
      } else if (frac_digits++ == 9) {
        round_up = text[i] >= '5';  // the 10th digit rounds; later ones cannot change a half-up
      }
    }
  }
  // An int64 of ns reaches 9.2e9 s (the year 2262): beyond it a stamp is refused, not wrapped.
  const bool plain = i == text.size() && whole_digits + frac_digits > 0 && whole_digits <= 10 && whole < 9200000000;
  if (plain) {
    for (int k = std::min(frac_digits, 9); k < 9; ++k) frac *= 10;
    const std::int64_t v = whole * 1000000000 + frac + (round_up ? 1 : 0);
    ns = neg ? -v : v;
    return true;
  }
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(x) || std::abs(x) > 9.2e9) return false;
  ns = secondsToNs(x);
  return true;
}

double nsToSeconds(std::int64_t ns, std::int64_t origin_ns) {
  const std::int64_t d = ns - origin_ns;
  // Below 2^53 the difference is an exact double and one division rounds once; above it, the whole
  // seconds and the fraction are converted apart (each exact) so that the error stays < 1 ulp.
  if (std::abs(d) < (std::int64_t{1} << 53)) return static_cast<double>(d) / 1e9;
  return static_cast<double>(d / 1000000000) + static_cast<double>(d % 1000000000) / 1e9;
}

namespace {
// The 8 fields of a TUM line into v; "" when they parse, else what is wrong with them (the field
// by name: `nan`, `inf` and other non-finite values are read as numbers and then refused).
std::string parseTumFields(const std::string& line, double v[8]) {
  static const char* const kNames[8] = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
  std::istringstream ss(line);
  std::string tok;
  int k = 0;
  for (; k < 8 && (ss >> tok); ++k) {
    char* end = nullptr;
    v[k] = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0')
      return fmt::format("field {} ('{}') of 't x y z qx qy qz qw' is not a number: '{}'.", k + 1, kNames[k], tok);
    if (!std::isfinite(v[k]))
      return fmt::format("field {} ('{}') of 't x y z qx qy qz qw' is '{}', not a finite number.", k + 1, kNames[k],
                         tok);
  }
  if (k < 8) return fmt::format("a TUM line needs 8 numbers 't x y z qx qy qz qw' but this one has {}.", k);
  return "";
}
}  // namespace

namespace {
/// The next pose row of a TUM file (comments and blank lines skipped; commas taken for spaces),
/// its stamp read from the text to integer ns (strtod's double has lost the ns at 1.4e9 s) and
/// checked to increase against `prev_ns`.  The one row parser of readTum and TumReader.
bool nextTumRow(std::istream& in, const std::string& path, int& line_no, std::int64_t origin_ns, bool& have,
                std::int64_t& prev_ns, StampedPose& p) {
  std::string line;
  while (std::getline(in, line)) {
    ++line_no;
    size_t i = line.find_first_not_of(" \t\r");
    if (i == std::string::npos || line[i] == '#') continue;
    for (char& c : line)
      if (c == ',') c = ' ';
    double v[8];
    if (const std::string bad = parseTumFields(line, v); !bad.empty())
      throw InputError(fmt::format("{}:{}: {}", path, line_no, bad));
    std::int64_t ns = 0;
    std::istringstream first(line);
    std::string stamp;
    first >> stamp;
    if (!parseStampNs(stamp, ns))
      throw InputError(fmt::format("{}:{}: field 1 ('t') of 't x y z qx qy qz qw' is '{}', not a time in seconds "
                                   "within 9.2e9 s.",
                                   path, line_no, stamp));
    p.t = nsToSeconds(ns, origin_ns);
    p.p = Vec3(v[1], v[2], v[3]);
    Quat q(v[7], v[4], v[5], v[6]);
    const double qn = q.norm();
    if (std::abs(qn - 1.0) > 1e-2)
      throw InputError(fmt::format("{}:{}: quaternion norm is {:.4f}, not 1.", path, line_no, qn));
    p.q = q.normalized();
    if (have && ns <= prev_ns)
      throw InputError(fmt::format("{}:{}: timestamps must increase ({} after {}).", path, line_no, stamp,
                                   formatStamp(prev_ns, 0.0)));
    have = true;
    prev_ns = ns;
    return true;
  }
  return false;
}
}  // namespace

std::vector<StampedPose> readTum(const std::string& path, std::int64_t origin_ns) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the trajectory file.");
  std::vector<StampedPose> out;
  int line_no = 0;
  bool have = false;
  std::int64_t prev_ns = 0;
  StampedPose p;
  while (nextTumRow(in, path, line_no, origin_ns, have, prev_ns, p)) out.push_back(p);
  return out;
}

// ------------------------------------------------------------------ streamed, atomic output
StreamedFile::StreamedFile(std::string path, std::string what) : path_(std::move(path)), what_(std::move(what)) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto st = fs::status(path_, ec);
  direct_ = !ec && fs::exists(st) && !fs::is_regular_file(st);
  if (!ec && fs::is_directory(st))
    throw InputError(fmt::format("{}: cannot write the {} (it is a folder).", path_, what_));
  tmp_ = direct_ ? path_ : path_ + ".partial";
  errno = 0;
  f_ = std::fopen(tmp_.c_str(), "w");
  if (!f_) fail("open", errno);
}

StreamedFile::StreamedFile(StreamedFile&& o) noexcept { *this = std::move(o); }
StreamedFile& StreamedFile::operator=(StreamedFile&& o) noexcept {
  if (this != &o) {
    if (f_) abandon();
    path_ = std::move(o.path_);
    tmp_ = std::move(o.tmp_);
    what_ = std::move(o.what_);
    f_ = std::exchange(o.f_, nullptr);
    direct_ = o.direct_;
    lines_ = o.lines_;
  }
  return *this;
}

StreamedFile::~StreamedFile() {
  if (f_) abandon();
}

void StreamedFile::fail(const std::string& op, int err) {
  const std::string reason = err ? std::strerror(err) : "unknown error";
  // What was written stays under the partial name (the destructor decides), never the final one.
  if (op == "rename")
    throw InputError(fmt::format("{}: cannot rename it to {} ({}).", tmp_, path_, reason));
  throw InputError(fmt::format("{}: cannot write the {} ({}).", path_, what_, reason));
}

void StreamedFile::line(const std::string& text, bool data) {
  if (!f_) throw Error(fmt::format("{}: write after the file was closed", path_));
  errno = 0;
  if (std::fwrite(text.data(), 1, text.size(), f_) != text.size() || std::fputc('\n', f_) == EOF) fail("write", errno);
  if (data) ++lines_;
}

void StreamedFile::finish() {
  if (!f_) throw Error(fmt::format("{}: finished twice", path_));
  errno = 0;
  if (std::fflush(f_) != 0) fail("write", errno);
  FILE* f = std::exchange(f_, nullptr);
  errno = 0;
  if (std::fclose(f) != 0) {
    const int err = errno;
    if (!direct_ && lines_ == 0) std::remove(tmp_.c_str());
    fail("write", err);
  }
  if (direct_) return;
  errno = 0;
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) fail("rename", errno);
}

std::string StreamedFile::abandon() {
  if (!f_) return {};
  std::fclose(std::exchange(f_, nullptr));
  if (direct_) return {};
  if (lines_ == 0) {
    std::remove(tmp_.c_str());
    return {};
  }
  return tmp_;
}

std::string tumLine(const StampedPose& p, std::int64_t origin_ns) {
  return fmt::format("{} {:.6f} {:.6f} {:.6f} {:.9f} {:.9f} {:.9f} {:.9f}", formatStamp(origin_ns, p.t), p.p.x(),
                     p.p.y(), p.p.z(), p.q.x(), p.q.y(), p.q.z(), p.q.w());
}

void writeTum(const std::string& path, const std::vector<StampedPose>& poses, std::int64_t origin_ns) {
  StreamedFile f(path, "trajectory file");
  f.line("# t x y z qx qy qz qw", false);
  for (const auto& p : poses) f.line(tumLine(p, origin_ns));
  f.finish();
}

static const std::vector<std::string> kCovHeader = {"t",   "pxx", "pxy", "pxz", "pyy", "pyz", "pzz",
                                                    "rxx", "rxy", "rxz", "ryy", "ryz", "rzz"};

std::vector<PoseCovariance> readCovarianceCsv(const std::string& path, std::int64_t origin_ns) {
  CsvReader r(path, kCovHeader);
  std::vector<PoseCovariance> out;
  std::vector<double> v;
  auto sym = [](const double* u) {
    Eigen::Matrix3d M;
    M << u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5];
    return M;
  };
  while (r.next(v)) {
    for (size_t i = 0; i < v.size(); ++i)
      if (!std::isfinite(v[i])) throw r.error(i, "is not a finite number.");
    PoseCovariance c;
    std::int64_t ns = 0;
    if (!parseStampNs(r.field(0), ns)) throw r.error(0, "is not a time in seconds within 9.2e9 s.");
    c.t = nsToSeconds(ns, origin_ns);
    c.P_pos = sym(&v[1]);
    c.P_rot = sym(&v[7]);
    out.push_back(c);
  }
  return out;
}

std::string covarianceHeader() { return "t,pxx,pxy,pxz,pyy,pyz,pzz,rxx,rxy,rxz,ryy,ryz,rzz"; }

std::string covarianceLine(const PoseCovariance& c, std::int64_t origin_ns) {
  const auto& P = c.P_pos;
  const auto& R = c.P_rot;
  // A covariance that overflowed (a prior of 1e308) is not a result: readers would take 'inf' as data.
  if (!P.allFinite() || !R.allFinite() || !std::isfinite(c.t))
    throw RunError(c.t, fmt::format("the pose covariance at t = {:.6f} s is not finite (a prior or noise figure too large?)", c.t));
  return fmt::format("{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}",
                     formatStamp(origin_ns, c.t),
                     P(0, 0), P(0, 1), P(0, 2), P(1, 1), P(1, 2), P(2, 2), R(0, 0), R(0, 1), R(0, 2), R(1, 1), R(1, 2),
                     R(2, 2));
}

void writeCovarianceCsv(const std::string& path, const std::vector<PoseCovariance>& covs, std::int64_t origin_ns) {
  StreamedFile f(path, "covariance file");
  f.line(covarianceHeader(), false);
  for (const auto& c : covs) f.line(covarianceLine(c, origin_ns));
  f.finish();
}

// ------------------------------------------------------------------ streamed reading (issue 24)
struct TumReader::Impl {
  std::string path;
  std::ifstream in;
  int line_no = 0;
  bool have = false;
  std::int64_t prev_ns = 0;
};

TumReader::TumReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->in.open(path);
  if (!impl_->in) throw InputError(path + ": cannot open the trajectory file.");
}

TumReader::~TumReader() = default;

bool TumReader::next(StampedPose& p) {
  Impl& I = *impl_;
  return nextTumRow(I.in, I.path, I.line_no, 0, I.have, I.prev_ns, p);
}

}  // namespace dvio
