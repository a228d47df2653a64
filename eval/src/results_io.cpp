#include "dvio/eval/results_io.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>

#include "dvio/csv.hpp"
#include "dvio/error.hpp"

namespace dvio::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kDigits = 0;  // the shortest text that reads back to the same double
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

const std::vector<std::string> kPoseColumns = {
    "t",        "distance_m", "gt_x",     "gt_y",     "gt_z",     "gt_qx",    "gt_qy",     "gt_qz",
    "gt_qw",    "est_x",      "est_y",    "est_z",    "est_qx",   "est_qy",   "est_qz",    "est_qw",
    "e_x_m",    "e_y_m",      "e_z_m",    "e_3d_m",   "e_xy_m",   "e_rot_deg", "in_window", "nees_position",
    "nees_orientation"};
const std::vector<std::string> kPairColumns = {"i",           "j",        "t_i",     "t_j",
                                               "distance_i_m", "length_m", "e_trans_m", "e_rot_deg"};

void writeFile(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw InputError(fmt::format("{}: cannot write the file ({}).", path.string(), std::strerror(errno)));
  f << text;
  f.close();
  if (!f) throw InputError(fmt::format("{}: writing the file failed ({}).", path.string(), std::strerror(errno)));
}

std::string header(const std::vector<std::string>& cols) {
  std::string s;
  for (std::size_t i = 0; i < cols.size(); ++i) s += (i ? "," : "") + cols[i];
  return s + "\n";
}

// The shortest text that reads back to the same double (fmt's default), "" when not finite.
std::string exact(double v) { return std::isfinite(v) ? fmt::format("{}", v) : std::string(); }

// The summary's JSON, parsed; errors name the file.
json parseJson(const fs::path& path) {
  std::ifstream f(path);
  if (!f) throw InputError(path.string() + ": cannot open the saved evaluation (no summary.json there).");
  try {
    return json::parse(f);
  } catch (const json::exception& e) {
    throw InputError(fmt::format("{}: not valid JSON ({}).", path.string(), e.what()));
  }
}

// Field access that names the file and the key on a missing or mistyped entry.
struct Reader {
  std::string file;
  const json& at(const json& j, const std::string& key) const {
    if (!j.is_object() || !j.contains(key)) throw InputError(fmt::format("{}: key '{}' is missing.", file, key));
    return j.at(key);
  }
  double num(const json& j, const std::string& key) const {
    const json& v = at(j, key);
    if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
    if (!v.is_number()) throw InputError(fmt::format("{}: key '{}' should be a number.", file, key));
    return v.get<double>();
  }
  std::size_t count(const json& j, const std::string& key) const {
    const json& v = at(j, key);
    if (!v.is_number_unsigned()) throw InputError(fmt::format("{}: key '{}' should be a count.", file, key));
    return v.get<std::size_t>();
  }
  std::string str(const json& j, const std::string& key) const {
    const json& v = at(j, key);
    if (!v.is_string()) throw InputError(fmt::format("{}: key '{}' should be a string.", file, key));
    return v.get<std::string>();
  }
  bool flag(const json& j, const std::string& key) const {
    const json& v = at(j, key);
    if (!v.is_boolean()) throw InputError(fmt::format("{}: key '{}' should be true or false.", file, key));
    return v.get<bool>();
  }
  std::vector<std::string> strings(const json& j, const std::string& key) const {
    const json& v = at(j, key);
    if (!v.is_array()) throw InputError(fmt::format("{}: key '{}' should be a list.", file, key));
    std::vector<std::string> out;
    for (const json& x : v) {
      if (!x.is_string()) throw InputError(fmt::format("{}: key '{}' should list strings.", file, key));
      out.push_back(x.get<std::string>());
    }
    return out;
  }
  template <typename Parse>
  auto parsed(const json& j, const std::string& key, Parse parse) const {
    const std::string s = str(j, key);
    try {
      return parse(s);
    } catch (const Error& e) {
      throw InputError(fmt::format("{}: key '{}': {}", file, key, e.what()));
    }
  }
};

EvalResult readAte(const Reader& rd, const json& j) {
  EvalResult r;
  EvalOptions& o = r.options;
  o.gt_name = rd.str(j, "gt");
  o.est_name = rd.str(j, "est");
  o.align = rd.parsed(j, "align", parseAlignMode);
  o.align_window = rd.num(j, "align_window_s");
  o.association.max_dt = rd.num(j, "max_dt_s");
  o.association.interpolate = rd.flag(j, "interpolate");
  // Keys added with issue 26; results saved before them read with the old rule's meaning.
  if (j.contains("max_interpolation_gap")) {
    const json& g = j.at("max_interpolation_gap");
    o.association.max_interpolation_gap = g.is_string() ? rd.parsed(j, "max_interpolation_gap", [](const std::string& t) {
      return parseInterpolationGap(t, "max_interpolation_gap");
    })
                                                        : rd.num(j, "max_interpolation_gap");
  }
  if (j.contains("gap_factor")) o.gap_factor = rd.num(j, "gap_factor");
  if (j.contains("association")) {
    const json& a = rd.at(j, "association");
    const std::string mode = rd.str(a, "mode");
    bool known = false;
    for (AssociationMode m : {AssociationMode::kNearest, AssociationMode::kInterpolateReference,
                              AssociationMode::kInterpolateEstimate})
      if (mode == associationModeName(m)) {
        r.association.mode = m;
        known = true;
      }
    if (!known) throw InputError(fmt::format("{}: key 'mode' should name an association rule, not '{}'.", rd.file, mode));
    r.association.reference_period = rd.num(a, "reference_period_s");
    r.association.estimate_period = rd.num(a, "estimate_period_s");
    r.association.interpolation_gap = rd.num(a, "interpolation_gap_s");
    r.n_interpolated = rd.count(a, "interpolated");
  }
  if (j.contains("coverage")) {
    const json& c = rd.at(j, "coverage");
    r.n_gt_in_span = rd.count(c, "gt_in_estimate_span");
    r.n_est_in_span = rd.count(c, "estimate_in_gt_span");
    for (const auto& [key, lo, hi] : {std::tuple<const char*, double*, double*>{"gt_span_s", &r.gt_first, &r.gt_last},
                                      {"estimate_span_s", &r.est_first, &r.est_last}}) {
      const json& v = rd.at(c, key);
      if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
        throw InputError(fmt::format("{}: key '{}' should be two numbers.", rd.file, key));
      *lo = v[0].get<double>();
      *hi = v[1].get<double>();
    }
  }
  o.min_travel = rd.num(j, "min_travel_m");
  const json& poses = rd.at(j, "poses");
  r.n_gt = rd.count(poses, "gt");
  r.n_est = rd.count(poses, "est");
  r.n_pairs = rd.count(poses, "associated");
  r.n_align = rd.count(poses, "alignment");
  r.t_first = rd.num(j, "t_first_s");
  r.t_last = rd.num(j, "t_last_s");
  const json& a = rd.at(j, "alignment");
  const json& R = rd.at(a, "rotation");
  const json& t = rd.at(a, "translation_m");
  if (!R.is_array() || R.size() != 3 || !t.is_array() || t.size() != 3)
    throw InputError(rd.file + ": key 'alignment' should hold a 3x3 rotation and a 3-vector translation.");
  for (int i = 0; i < 3; ++i) {
    if (!R[i].is_array() || R[i].size() != 3) throw InputError(rd.file + ": key 'rotation' should be 3x3.");
    for (int k = 0; k < 3; ++k) r.alignment.R(i, k) = R[i][k].get<double>();
    r.alignment.t(i) = t[i].get<double>();
  }
  r.alignment.s = rd.num(a, "scale");
  r.rmse_x = rd.num(j, "rmse_x_m");
  r.rmse_y = rd.num(j, "rmse_y_m");
  r.xy_paper = rd.num(j, "xy_paper_m");
  r.rmse_planar = rd.num(j, "rmse_planar_m");
  r.rmse_z = rd.num(j, "rmse_z_m");
  r.rmse_3d = rd.num(j, "rmse_3d_m");
  r.mean_3d = rd.num(j, "mean_3d_m");
  r.max_3d = rd.num(j, "max_3d_m");
  r.t_max_3d = rd.num(j, "t_max_3d_s");
  r.rmse_rot_deg = rd.num(j, "rmse_orientation_deg");
  r.max_rot_deg = rd.num(j, "max_orientation_deg");
  r.final_error_3d = rd.num(j, "final_error_3d_m");
  r.final_error_xy = rd.num(j, "final_error_xy_m");
  r.path_length = rd.num(j, "path_length_m");
  r.drift_percent = rd.num(j, "drift_percent");
  r.align_used = rd.parsed(j, "align_used", parseAlignMode);
  r.extent = rd.num(j, "extent_m");
  r.is_static = rd.flag(j, "static");
  r.warnings = rd.strings(j, "warnings");
  const json& nees = rd.at(j, "nees");
  if (!nees.is_null()) {
    r.has_nees = true;
    r.nees.frame = rd.parsed(nees, "frame", parseNeesFrame);
    r.options.nees_frame = r.nees.frame;
    r.nees.poses = rd.count(nees, "poses");
    r.nees.position = rd.num(nees, "position");
    r.nees.orientation = rd.num(nees, "orientation");
  }
  return r;
}

Stats readStats(const Reader& rd, const json& j) {
  Stats s;
  s.n = rd.count(j, "n");
  s.rmse = rd.num(j, "rmse");
  s.mean = rd.num(j, "mean");
  s.median = rd.num(j, "median");
  s.std = rd.num(j, "std");
  s.min = rd.num(j, "min");
  s.max = rd.num(j, "max");
  return s;
}

RpeResult readRpe(const Reader& rd, const json& j) {
  RpeResult r;
  r.options.delta = rd.num(j, "delta");
  r.options.unit = rd.parsed(j, "delta_unit", parseDeltaUnit);
  r.options.all_pairs = rd.flag(j, "all_pairs");
  r.options.delta_tol = rd.num(j, "delta_tol");
  r.trans = readStats(rd, rd.at(j, "translation_m"));
  r.rot = readStats(rd, rd.at(j, "rotation_deg"));
  const json& segs = rd.at(j, "segments");
  if (!segs.is_array()) throw InputError(rd.file + ": key 'segments' should be a list.");
  for (const json& g : segs) {
    RpeSegment s;
    s.length = rd.num(g, "length_m");
    s.n = rd.count(g, "n");
    s.trans_percent = rd.num(g, "translation_percent");
    s.rot_deg_per_100m = rd.num(g, "rotation_deg_per_100m");
    r.segments.push_back(s);
    r.options.segments.push_back(s.length);
  }
  r.kitti_trans_percent = rd.num(j, "kitti_translation_percent");
  r.kitti_rot_deg_per_100m = rd.num(j, "kitti_rotation_deg_per_100m");
  r.warnings = rd.strings(j, "warnings");
  return r;
}

}  // namespace

void saveEvaluation(const std::string& dir_name, const SavedEvaluation& e) {
  const fs::path dir(dir_name);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create the folder ({}).", dir_name, ec.message()));

  std::string summary = "{\n  \"label\": " + jsonString(e.label) + ",\n  \"ate\": ";
  std::string ate = toJson(e.ate, kDigits);
  // Indent the ATE object by two spaces (it is printed as a top-level object).
  std::string indented;
  for (std::size_t i = 0; i < ate.size(); ++i) {
    indented += ate[i];
    if (ate[i] == '\n' && i + 1 < ate.size()) indented += "  ";
  }
  while (!indented.empty() && indented.back() == '\n') indented.pop_back();
  summary += indented + ",\n  \"rpe\": " + (e.rpe ? rpeToJson(*e.rpe, kDigits) : std::string("null")) + "\n}\n";
  writeFile(dir / "summary.json", summary);

  std::string poses = header(kPoseColumns);
  for (const PoseError& p : e.ate.poses) {
    std::string row = fmt::format("{},{}", exact(p.t), exact(p.distance));
    for (const Vec3* v : {&p.p_gt}) row += fmt::format(",{},{},{}", exact(v->x()), exact(v->y()), exact(v->z()));
    row += fmt::format(",{},{},{},{}", exact(p.q_gt.x()), exact(p.q_gt.y()), exact(p.q_gt.z()), exact(p.q_gt.w()));
    row += fmt::format(",{},{},{}", exact(p.p_est.x()), exact(p.p_est.y()), exact(p.p_est.z()));
    row += fmt::format(",{},{},{},{}", exact(p.q_est.x()), exact(p.q_est.y()), exact(p.q_est.z()), exact(p.q_est.w()));
    row += fmt::format(",{},{},{},{},{},{},{},{},{}\n", exact(p.e_p.x()), exact(p.e_p.y()), exact(p.e_p.z()),
                       exact(p.e_p.norm()), exact(p.errorXY()), exact(p.e_rot * kRadToDeg), p.in_window ? 1 : 0,
                       exact(p.nees_p), exact(p.nees_r));
    poses += row;
  }
  writeFile(dir / "poses.csv", poses);

  const fs::path rpe_csv = dir / "rpe.csv";
  if (e.rpe) {
    std::string pairs = header(kPairColumns);
    for (const RpePair& p : e.rpe->pairs)
      pairs += fmt::format("{},{},{},{},{},{},{},{}\n", p.i, p.j, exact(p.t_i), exact(p.t_j), exact(p.distance_i),
                           exact(p.length), exact(p.e_trans), exact(p.e_rot_deg));
    writeFile(rpe_csv, pairs);
  } else {
    fs::remove(rpe_csv, ec);  // a stale one from an earlier --rpe would contradict the summary
  }
}

SavedEvaluation loadEvaluation(const std::string& dir_name) {
  const fs::path dir(dir_name);
  const fs::path summary = dir / "summary.json";
  const json j = parseJson(summary);
  const Reader rd{summary.string()};
  SavedEvaluation e;
  e.label = rd.str(j, "label");
  e.ate = readAte(rd, rd.at(j, "ate"));
  const json& rpe = rd.at(j, "rpe");
  if (!rpe.is_null()) e.rpe = readRpe(rd, rpe);

  CsvReader poses((dir / "poses.csv").string(), kPoseColumns);
  std::vector<double> v;
  while (poses.next(v)) {
    for (std::size_t i = 0; i < 23; ++i)
      if (!std::isfinite(v[i])) throw poses.error(i, "is not a finite number.");
    PoseError p;
    p.t = v[0];
    p.distance = v[1];
    p.p_gt = Vec3(v[2], v[3], v[4]);
    p.q_gt = Quat(v[8], v[5], v[6], v[7]);
    p.p_est = Vec3(v[9], v[10], v[11]);
    p.q_est = Quat(v[15], v[12], v[13], v[14]);
    p.e_p = Vec3(v[16], v[17], v[18]);
    p.e_rot = v[21] / kRadToDeg;
    p.in_window = v[22] != 0.0;
    p.nees_p = v[23];
    p.nees_r = v[24];
    e.ate.poses.push_back(p);
  }
  if (e.ate.poses.size() != e.ate.n_pairs)
    throw InputError(fmt::format("{}: {} poses, but summary.json says {} were associated.",
                                 (dir / "poses.csv").string(), e.ate.poses.size(), e.ate.n_pairs));
  if (e.rpe) {
    CsvReader pairs((dir / "rpe.csv").string(), kPairColumns);
    while (pairs.next(v)) {
      for (std::size_t i = 0; i < v.size(); ++i)
        if (!std::isfinite(v[i])) throw pairs.error(i, "is not a finite number.");
      RpePair p;
      p.i = static_cast<std::size_t>(v[0]);
      p.j = static_cast<std::size_t>(v[1]);
      p.t_i = v[2];
      p.t_j = v[3];
      p.distance_i = v[4];
      p.length = v[5];
      p.e_trans = v[6];
      p.e_rot_deg = v[7];
      e.rpe->pairs.push_back(p);
    }
    if (e.rpe->pairs.size() != e.rpe->trans.n)
      throw InputError(fmt::format("{}: {} pairs, but summary.json says {}.", (dir / "rpe.csv").string(),
                                   e.rpe->pairs.size(), e.rpe->trans.n));
  }
  return e;
}

std::vector<std::string> evaluationFolders(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(dir + ": no such folder of saved evaluation results.");
  if (fs::is_regular_file(fs::path(dir) / "summary.json", ec)) return {dir};
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.is_directory() && fs::is_regular_file(entry.path() / "summary.json")) out.push_back(entry.path().string());
  std::sort(out.begin(), out.end());
  if (out.empty())
    throw InputError(dir + ": holds no saved evaluation (no summary.json in it or its sub-folders; write one with "
                           "`dvio eval --save DIR`).");
  return out;
}

}  // namespace dvio::eval
