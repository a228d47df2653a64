#include "dvio/runtime/trajectory_io.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "dvio/csv.hpp"
#include "dvio/error.hpp"

namespace dvio {

std::vector<StampedPose> readTum(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the trajectory file.");
  std::vector<StampedPose> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    size_t i = line.find_first_not_of(" \t\r");
    if (i == std::string::npos || line[i] == '#') continue;
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream ss(line);
    double v[8];
    int k = 0;
    while (k < 8 && (ss >> v[k])) ++k;
    if (k < 8)
      throw InputError(fmt::format("{}:{}: a TUM line needs 8 numbers 't x y z qx qy qz qw' but this one has {}.",
                                   path, n, k));
    for (double x : v)
      if (!std::isfinite(x)) throw InputError(fmt::format("{}:{}: non-finite value in a TUM line.", path, n));
    StampedPose p;
    p.t = v[0];
    p.p = Vec3(v[1], v[2], v[3]);
    Quat q(v[7], v[4], v[5], v[6]);
    const double qn = q.norm();
    if (std::abs(qn - 1.0) > 1e-2)
      throw InputError(fmt::format("{}:{}: quaternion norm is {:.4f}, not 1.", path, n, qn));
    p.q = q.normalized();
    if (!out.empty() && p.t <= out.back().t)
      throw InputError(fmt::format("{}:{}: timestamps must increase ({} after {}).", path, n, p.t, out.back().t));
    out.push_back(p);
  }
  return out;
}

void writeTum(const std::string& path, const std::vector<StampedPose>& poses) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError(path + ": cannot write the trajectory file.");
  std::fprintf(f, "# t x y z qx qy qz qw\n");
  for (const auto& p : poses)
    std::fprintf(f, "%.6f %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n", p.t, p.p.x(), p.p.y(), p.p.z(), p.q.x(), p.q.y(),
                 p.q.z(), p.q.w());
  std::fclose(f);
}

static const std::vector<std::string> kCovHeader = {"t",   "pxx", "pxy", "pxz", "pyy", "pyz", "pzz",
                                                    "rxx", "rxy", "rxz", "ryy", "ryz", "rzz"};

std::vector<PoseCovariance> readCovarianceCsv(const std::string& path) {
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
    c.t = v[0];
    c.P_pos = sym(&v[1]);
    c.P_rot = sym(&v[7]);
    out.push_back(c);
  }
  return out;
}

void writeCovarianceCsv(const std::string& path, const std::vector<PoseCovariance>& covs) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError(path + ": cannot write the covariance file.");
  std::fprintf(f, "t,pxx,pxy,pxz,pyy,pyz,pzz,rxx,rxy,rxz,ryy,ryz,rzz\n");
  for (const auto& c : covs) {
    const auto& P = c.P_pos;
    const auto& R = c.P_rot;
    std::fprintf(f, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", c.t, P(0, 0), P(0, 1), P(0, 2),
                 P(1, 1), P(1, 2), P(2, 2), R(0, 0), R(0, 1), R(0, 2), R(1, 1), R(1, 2), R(2, 2));
  }
  std::fclose(f);
}

}  // namespace dvio
