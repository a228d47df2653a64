#include "dvio/eval/evaluate.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <string>

#include "dvio/error.hpp"

namespace dvio::eval {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::string spanOf(const std::vector<StampedPose>& v) {
  return fmt::format("{:.3f} to {:.3f} s", v.front().t, v.back().t);
}

// Yaw + translation that puts the first estimated pose on the first ground-truth pose: the
// filter's initial frame expressed in the ground truth's (see NeesFrame::kInitialPose).
Similarity initialFrame(const PosePair& first) {
  Similarity f;
  const double dyaw = yawOf(first.gt.q.toRotationMatrix() * first.est.q.toRotationMatrix().transpose());
  f.R = Eigen::AngleAxisd(dyaw, Vec3::UnitZ()).toRotationMatrix();
  f.t = first.gt.p - f.R * first.est.p;
  return f;
}

// Mean NEES over the poses that have a covariance row at the estimate's time (Bar-Shalom, Li &
// Kirubarajan 2001; the consistency figure OpenVINS reports): position e_pᵀ P_pos⁻¹ e_p with the
// covariance carried through the frame change (s² R P Rᵀ); orientation θᵀ P_rot⁻¹ θ with
// θ = Log(R̂ᵀ R), the IMU-frame error of R = R̂ Exp(θ) (docs/conventions.md), which a global
// rotation of the estimate leaves unchanged.
NeesResult computeNees(const std::vector<PosePair>& pairs, const Similarity& frame,
                       const std::vector<PoseCovariance>& cov_in, const EvalOptions& o) {
  std::vector<PoseCovariance> cov = cov_in;
  std::sort(cov.begin(), cov.end(), [](const PoseCovariance& a, const PoseCovariance& b) { return a.t < b.t; });
  const Mat3& R = frame.R;
  const double s2 = frame.s * frame.s;
  double sum_p = 0.0, sum_r = 0.0;
  std::size_t n = 0;
  for (const PosePair& pair : pairs) {
    auto it = std::lower_bound(cov.begin(), cov.end(), pair.t, [](const PoseCovariance& c, double t) { return c.t < t; });
    const PoseCovariance* c = nullptr;
    double best = o.covariance_max_dt + 1e-12;
    if (it != cov.end() && std::abs(it->t - pair.t) <= best) {
      c = &*it;
      best = std::abs(it->t - pair.t);
    }
    if (it != cov.begin() && std::abs(std::prev(it)->t - pair.t) <= best) c = &*std::prev(it);
    if (!c) continue;

    const Mat3 P_pos = s2 * R * c->P_pos * R.transpose();
    const Eigen::LLT<Mat3> llt_p(P_pos);
    if (!P_pos.allFinite() || llt_p.info() != Eigen::Success)
      throw InputError(
          fmt::format("{}: the position covariance at t = {:.6f} s is not positive definite.", o.cov_name, c->t));
    const Eigen::LLT<Mat3> llt_r(c->P_rot);
    if (!c->P_rot.allFinite() || llt_r.info() != Eigen::Success)
      throw InputError(
          fmt::format("{}: the orientation covariance at t = {:.6f} s is not positive definite.", o.cov_name, c->t));
    const Vec3 e_p = frame.apply(pair.est.p) - pair.gt.p;
    sum_p += e_p.dot(llt_p.solve(e_p));
    const Vec3 theta = logQuat(frame.apply(pair.est.q).conjugate() * pair.gt.q);
    sum_r += theta.dot(llt_r.solve(theta));
    ++n;
  }
  if (n == 0)
    throw InputError(fmt::format("{}: no covariance row has the timestamp (within {} s) of an associated pose of {}.",
                                 o.cov_name, o.covariance_max_dt, o.est_name));
  NeesResult out;
  out.frame = o.nees_frame;
  out.poses = n;
  out.position = sum_p / static_cast<double>(n);
  out.orientation = sum_r / static_cast<double>(n);
  return out;
}

}  // namespace

NeesFrame parseNeesFrame(const std::string& name) {
  if (name == "initial") return NeesFrame::kInitialPose;
  if (name == "alignment") return NeesFrame::kAlignment;
  throw UsageError(fmt::format("unknown NEES frame '{}'; use initial or alignment.", name));
}

const char* neesFrameName(NeesFrame frame) {
  return frame == NeesFrame::kInitialPose ? "initial" : "alignment";
}

EvalResult evaluate(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est, const EvalOptions& options,
                    const std::vector<PoseCovariance>* cov) {
  if (!(options.align_window >= 0.0))
    throw UsageError(
        fmt::format("the alignment window must be 0 (whole run) or positive, not {} s.", options.align_window));
  if (gt.empty()) throw InputError(options.gt_name + ": the ground-truth trajectory has no poses.");
  if (est.empty()) throw InputError(options.est_name + ": the estimated trajectory has no poses.");

  EvalResult r;
  r.options = options;
  r.n_gt = gt.size();
  r.n_est = est.size();
  const std::vector<PosePair> pairs = associate(gt, est, options.association);
  if (pairs.empty())
    throw InputError(
        fmt::format("{}: no pose lies within {} s of a ground-truth pose of {} (estimate {}, ground truth {}).",
                    options.est_name, options.association.max_dt, options.gt_name, spanOf(est), spanOf(gt)));
  r.n_pairs = pairs.size();
  r.t_first = pairs.front().t;
  r.t_last = pairs.back().t;

  // Alignment fitted over the first `align_window` seconds only, then applied to the whole run
  // (paper Sec. V-B: 90 s, about 10 m, at the beginning).
  std::vector<Vec3> win_est, win_gt;
  for (const PosePair& p : pairs) {
    if (options.align_window > 0.0 && p.t - r.t_first > options.align_window + 1e-9) break;
    win_est.push_back(p.est.p);
    win_gt.push_back(p.gt.p);
  }
  r.n_align = options.align == AlignMode::kNone ? 0 : win_est.size();
  const int need = minimumAlignmentPoses(options.align);
  if (static_cast<int>(win_est.size()) < need)
    throw InputError(fmt::format(
        "{}: only {} associated pose(s) lie in the alignment window (the first {} s), but {} alignment needs at "
        "least {}.",
        options.est_name, win_est.size(), options.align_window, alignModeName(options.align), need));
  if (options.align == AlignMode::kSe3 || options.align == AlignMode::kSim3) {
    // The paper's window is the start of a straight transect: nearly collinear points leave the
    // rotation about the path to the noise (Umeyama's rank condition barely holds).
    Vec3 mu = Vec3::Zero();
    for (const Vec3& p : win_gt) mu += p;
    mu /= static_cast<double>(win_gt.size());
    Mat3 scatter = Mat3::Zero();
    for (const Vec3& p : win_gt) scatter.noalias() += (p - mu) * (p - mu).transpose();
    const Vec3 lambda = Eigen::SelfAdjointEigenSolver<Mat3>(scatter).eigenvalues();  // ascending
    if (lambda(1) < kStraightWindowRatio * lambda(2))
      r.warning = fmt::format(
          "the ground truth in the alignment window is nearly a straight line (second/first principal variance "
          "{:.1e}), so the {} rotation about it is poorly determined; posyaw or a longer window is safer.",
          lambda(2) > 0.0 ? lambda(1) / lambda(2) : 0.0, alignModeName(options.align));
  }
  try {
    r.alignment = align(options.align, win_est, win_gt);
  } catch (const InputError& e) {
    throw InputError(options.est_name + ": " + e.what());
  }

  // Errors of the aligned estimate.
  r.poses.resize(pairs.size());
  double sx = 0.0, sy = 0.0, sz = 0.0, s3 = 0.0, sum3 = 0.0, srot = 0.0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const PosePair& p = pairs[i];
    PoseError& e = r.poses[i];
    e.t = p.t;
    e.p_gt = p.gt.p;
    e.q_gt = p.gt.q;
    e.p_est = r.alignment.apply(p.est.p);
    e.q_est = r.alignment.apply(p.est.q);
    e.e_p = e.p_est - e.p_gt;
    e.e_rot = Eigen::AngleAxisd(e.q_gt.conjugate() * e.q_est).angle();  // in [0, π]
    e.in_window = options.align != AlignMode::kNone && i < win_est.size();
    sx += e.e_p.x() * e.e_p.x();
    sy += e.e_p.y() * e.e_p.y();
    sz += e.e_p.z() * e.e_p.z();
    const double n3 = e.e_p.norm();
    s3 += n3 * n3;
    sum3 += n3;
    srot += e.e_rot * e.e_rot;
    if (n3 > r.max_3d) {
      r.max_3d = n3;
      r.t_max_3d = e.t;
    }
    r.max_rot_deg = std::max(r.max_rot_deg, e.e_rot * kRadToDeg);
    if (i > 0) r.path_length += (p.gt.p - pairs[i - 1].gt.p).norm();
  }
  const double n = static_cast<double>(pairs.size());
  r.rmse_x = std::sqrt(sx / n);
  r.rmse_y = std::sqrt(sy / n);
  r.rmse_z = std::sqrt(sz / n);
  r.xy_paper = 0.5 * (r.rmse_x + r.rmse_y);  // paper Table II: (0.39 + 1.82) / 2 = 1.11
  r.rmse_planar = std::sqrt((sx + sy) / n);
  r.rmse_3d = std::sqrt(s3 / n);
  r.mean_3d = sum3 / n;
  r.rmse_rot_deg = std::sqrt(srot / n) * kRadToDeg;
  r.final_error_3d = r.poses.back().e_p.norm();
  r.final_error_xy = r.poses.back().errorXY();
  if (r.path_length > 0.0) r.drift_percent = 100.0 * r.final_error_3d / r.path_length;

  if (cov) {
    const Similarity frame =
        options.nees_frame == NeesFrame::kInitialPose ? initialFrame(pairs.front()) : r.alignment;
    r.nees = computeNees(pairs, frame, *cov, options);
    r.has_nees = true;
  }
  return r;
}

namespace {

std::string num(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  return fmt::format("{:.{}f}", v, decimals);
}

std::string jsonNum(double v) {
  if (!std::isfinite(v)) return "null";
  return fmt::format("{:.9g}", v);
}

std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20)
          out += fmt::format("\\u{:04x}", static_cast<unsigned>(c));
        else
          out += c;
    }
  }
  return out + "\"";
}

std::string describeAlignment(const EvalResult& r) {
  const EvalOptions& o = r.options;
  if (o.align == AlignMode::kNone) return "none (estimate used as it is)";
  const std::string window =
      o.align_window > 0.0 ? fmt::format("the first {:g} s", o.align_window) : std::string("the whole run");
  const Similarity& T = r.alignment;
  std::string what = fmt::format("{} over {} ({} poses): yaw {:.2f} deg", alignModeName(o.align), window, r.n_align,
                                 T.yaw() * kRadToDeg);
  if (o.align != AlignMode::kPosYaw)
    what += fmt::format(", rotation {:.2f} deg", Eigen::AngleAxisd(T.R).angle() * kRadToDeg);
  what += fmt::format(", translation ({:.3f}, {:.3f}, {:.3f}) m", T.t.x(), T.t.y(), T.t.z());
  if (o.align == AlignMode::kSim3) what += fmt::format(", scale {:.5f}", T.s);
  return what;
}

}  // namespace

std::string formatTable(const EvalResult& r) {
  const EvalOptions& o = r.options;
  struct Row {
    std::string label, value, unit;
  };
  std::vector<Row> rows = {
      {"RMSE X", num(r.rmse_x, 3), "m"},
      {"RMSE Y", num(r.rmse_y, 3), "m"},
      {"XY, paper: (RMSE X + RMSE Y) / 2", num(r.xy_paper, 3), "m"},
      {"RMSE planar: sqrt(mean(dx^2 + dy^2))", num(r.rmse_planar, 3), "m"},
      {"RMSE Z", num(r.rmse_z, 3), "m"},
      {"RMSE 3D", num(r.rmse_3d, 3), "m"},
      {"mean 3D error", num(r.mean_3d, 3), "m"},
      {fmt::format("max 3D error (at t = {:.1f} s)", r.t_max_3d), num(r.max_3d, 3), "m"},
      {"RMSE orientation", num(r.rmse_rot_deg, 3), "deg"},
      {"max orientation error", num(r.max_rot_deg, 3), "deg"},
      {"final 3D error", num(r.final_error_3d, 3), "m"},
      {fmt::format("final drift (of {:.1f} m travelled)", r.path_length), num(r.drift_percent, 3), "%"},
  };
  if (r.has_nees) {
    rows.push_back(
        {fmt::format("NEES position ({} poses, {} frame, 3 if consistent)", r.nees.poses, neesFrameName(r.nees.frame)),
         num(r.nees.position, 3), ""});
    rows.push_back({fmt::format("NEES orientation ({} poses, {} frame, 3 if consistent)", r.nees.poses,
                                neesFrameName(r.nees.frame)),
                    num(r.nees.orientation, 3), ""});
  }
  std::size_t wl = 0, wv = 0;
  for (const Row& row : rows) {
    wl = std::max(wl, row.label.size());
    wv = std::max(wv, row.value.size());
  }
  std::string out = fmt::format("ATE of {} against {}\n", o.est_name, o.gt_name);
  out += fmt::format(
      "  poses:     {} associated of {} estimated and {} ground truth ({}, |dt| <= {:g} s), {:.1f} "
      "to {:.1f} s\n",
      r.n_pairs, r.n_est, r.n_gt, o.association.interpolate ? "interpolated" : "nearest", o.association.max_dt,
      r.t_first, r.t_last);
  out += "  alignment: " + describeAlignment(r) + "\n";
  if (!r.warning.empty()) out += "  warning:   " + r.warning + "\n";
  out += "  " + std::string(wl + wv + 6, '-') + "\n";
  for (const Row& row : rows) out += fmt::format("  {:<{}}  {:>{}} {}\n", row.label, wl, row.value, wv, row.unit);
  return out;
}

std::string toJson(const EvalResult& r) {
  const EvalOptions& o = r.options;
  const Similarity& T = r.alignment;
  std::string s = "{\n";
  auto kv = [&s](const std::string& key, const std::string& value, bool last = false) {
    s += "  " + jsonString(key) + ": " + value + (last ? "\n" : ",\n");
  };
  kv("gt", jsonString(o.gt_name));
  kv("est", jsonString(o.est_name));
  kv("align", jsonString(alignModeName(o.align)));
  kv("align_window_s", jsonNum(o.align_window));
  kv("max_dt_s", jsonNum(o.association.max_dt));
  kv("interpolate", o.association.interpolate ? "true" : "false");
  kv("poses", fmt::format("{{\"gt\": {}, \"est\": {}, \"associated\": {}, \"alignment\": {}}}", r.n_gt, r.n_est,
                          r.n_pairs, r.n_align));
  kv("t_first_s", jsonNum(r.t_first));
  kv("t_last_s", jsonNum(r.t_last));
  std::string rot = "[";
  for (int i = 0; i < 3; ++i)
    rot += fmt::format("{}[{}, {}, {}]", i ? ", " : "", jsonNum(T.R(i, 0)), jsonNum(T.R(i, 1)), jsonNum(T.R(i, 2)));
  rot += "]";
  kv("alignment",
     fmt::format("{{\"rotation\": {}, \"translation_m\": [{}, {}, {}], \"scale\": {}, \"yaw_deg\": {}}}", rot,
                 jsonNum(T.t.x()), jsonNum(T.t.y()), jsonNum(T.t.z()), jsonNum(T.s), jsonNum(T.yaw() * kRadToDeg)));
  kv("rmse_x_m", jsonNum(r.rmse_x));
  kv("rmse_y_m", jsonNum(r.rmse_y));
  kv("xy_paper_m", jsonNum(r.xy_paper));
  kv("rmse_planar_m", jsonNum(r.rmse_planar));
  kv("rmse_z_m", jsonNum(r.rmse_z));
  kv("rmse_3d_m", jsonNum(r.rmse_3d));
  kv("mean_3d_m", jsonNum(r.mean_3d));
  kv("max_3d_m", jsonNum(r.max_3d));
  kv("t_max_3d_s", jsonNum(r.t_max_3d));
  kv("rmse_orientation_deg", jsonNum(r.rmse_rot_deg));
  kv("max_orientation_deg", jsonNum(r.max_rot_deg));
  kv("final_error_3d_m", jsonNum(r.final_error_3d));
  kv("final_error_xy_m", jsonNum(r.final_error_xy));
  kv("path_length_m", jsonNum(r.path_length));
  kv("drift_percent", jsonNum(r.drift_percent));
  kv("warning", r.warning.empty() ? std::string("null") : jsonString(r.warning));
  kv("nees",
     r.has_nees ? fmt::format("{{\"frame\": \"{}\", \"poses\": {}, \"position\": {}, \"orientation\": {}}}",
                              neesFrameName(r.nees.frame), r.nees.poses, jsonNum(r.nees.position),
                              jsonNum(r.nees.orientation))
                : std::string("null"),
     true);
  s += "}\n";
  return s;
}

}  // namespace dvio::eval
