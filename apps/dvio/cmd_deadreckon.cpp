// `dvio deadreckon --data SOURCE`: the plain dead-reckoning baseline every real-data figure is
// compared with (docs/eval.md, "Dead-reckoning baseline").  No filter: the attitude of the ground
// truth at the first IMU sample, then gyro integration (no bias estimated; --gyro-bias subtracts a
// given one); the DVL's body-frame velocity, moved to the IMU through imu_T_dvl (lever arm ω × p),
// held between samples (zero-order hold), rotated into the world and integrated; the depth from
// the pressure sensor when there is one.  With ground truth it prints the final horizontal error
// against the distance travelled, and the ATE exactly as `dvio run` computes it.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "association_options.hpp"
#include "commands.hpp"
#include "dvio/error.hpp"
#include "dvio/eval/association.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/math.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/runtime/source.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace dvio::app {

namespace {

struct DeadReckonCli {
  std::string data, out;
  TopicsCli topics;
  std::vector<double> gyro_bias;
  std::string depth = "auto";
  std::string json;
  std::string align = eval::alignModeName(eval::kDefaultAlign);
  double align_window = eval::kDefaultAlignWindow;
};

/// What the dead reckoning did, beside its poses (the summary line and the JSON say it).
struct DeadReckoning {
  std::vector<StampedPose> poses;  ///< at every IMU sample, t after the source's time origin
  long dvl_valid = 0, dvl_invalid = 0;
  bool depth_from_pressure = false;
  bool attitude_from_groundtruth = false;
};

/// Depth (m, down) from the pressure readings at IMU time, linear between readings and held
/// beyond the first and last: the readings are few (1 Hz on A-KIT) and smooth.
class DepthTrack {
 public:
  DepthTrack(const Source& src, const DatasetMeta& m) {
    StreamReaderPtr r = src.openStream(mtype::kPressure);
    const double rho_g = m.water_density * m.gravity;
    while (MeasurementPtr x = r ? r->next() : nullptr) {
      const auto* p = dynamic_cast<const PressureReading*>(x.get());
      if (!p || !std::isfinite(p->pascal)) continue;
      const double t = p->t + m.time_offset_pressure;
      if (!t_.empty() && t <= t_.back()) continue;
      t_.push_back(t);
      d_.push_back((p->pascal - m.atmosphere_pa) / rho_g);
    }
  }
  bool empty() const { return t_.empty(); }
  double at(double t) const {
    if (t <= t_.front()) return d_.front();
    if (t >= t_.back()) return d_.back();
    const size_t i = static_cast<size_t>(std::upper_bound(t_.begin(), t_.end(), t) - t_.begin());
    const double f = (t - t_[i - 1]) / (t_[i] - t_[i - 1]);
    return d_[i - 1] + f * (d_[i] - d_[i - 1]);
  }

 private:
  std::vector<double> t_, d_;
};

/// The ground-truth pose at t: interpolated between the samples that bracket it, else the nearest
/// within 0.02 s (the association's tolerance); nullopt when there is none.
std::optional<StampedPose> groundTruthAt(const std::vector<StampedPose>& gt, double t) {
  if (gt.empty()) return std::nullopt;
  auto it = std::lower_bound(gt.begin(), gt.end(), t, [](const StampedPose& p, double x) { return p.t < x; });
  if (it != gt.end() && it->t == t) return *it;
  if (it != gt.begin() && it != gt.end()) return eval::interpolatePose(*std::prev(it), *it, t);
  const StampedPose& near = it == gt.end() ? gt.back() : *it;
  if (std::abs(near.t - t) <= eval::AssociationOptions{}.max_dt) return near;
  return std::nullopt;
}

/// The first pose: the ground truth's at the first IMU sample; without ground truth, level from
/// the first accelerometer sample with yaw 0 at the origin (the filter's G, docs/conventions.md).
StampedPose startPose(const std::vector<StampedPose>& gt, const ImuSample& s0, bool& from_gt) {
  if (const auto g = groundTruthAt(gt, s0.t)) {
    from_gt = true;
    return *g;
  }
  from_gt = false;
  StampedPose p;
  p.t = s0.t;
  // At rest a_m = Rᵀ (0, 0, g): the rotation taking the measured "up" onto +z.
  p.q = Quat::FromTwoVectors(s0.a.normalized(), Vec3::UnitZ());
  return p;
}

/// The held DVL velocity, as the IMU's velocity in the IMU frame: v_I = R_ID v_D − ω × p_D
/// (the DVL measures its own velocity, which includes the lever arm's rotation).
struct HeldVelocity {
  bool have = false;
  Vec3 v_I = Vec3::Zero();
};

DeadReckoning deadReckon(const Source& src, const std::vector<StampedPose>& gt, const Vec3& gyro_bias,
                         bool use_pressure) {
  const DatasetMeta& m = src.meta();
  ImuReaderPtr imu = src.openImu();
  StreamReaderPtr dvl = src.openStream(mtype::kDvl);
  if (!dvl)
    throw InputError(
        fmt::format("{}: the source has no DVL stream, so there is nothing to dead-reckon with.", src.uri()));
  ImuSample cur, nxt;
  if (!imu->next(cur)) throw InputError(fmt::format("{}: the IMU stream is empty.", src.uri()));

  DeadReckoning dr;
  std::optional<DepthTrack> depth;
  if (use_pressure) depth.emplace(src, m);
  dr.depth_from_pressure = depth && !depth->empty();
  StampedPose x = startPose(gt, cur, dr.attitude_from_groundtruth);
  x.t = cur.t;
  const Mat3 R_ID = m.imu_T_dvl.R();
  // The pressure port in the IMU frame: depth is measured there, not at the IMU.
  const Vec3 port_I = m.imu_T_dvl.p + R_ID * m.dvl_T_pressure.p;
  const double z_port0 = x.p.z() + (x.q * port_I).z();
  const double depth0 = dr.depth_from_pressure ? depth->at(x.t) : 0.0;

  HeldVelocity held;
  Vec3 omega = cur.w - gyro_bias;  // the rate over the current interval (mean of its two samples)
  auto advance = [&](double t_to) {
    const double dt = t_to - x.t;
    if (dt <= 0.0) return;
    const Quat half = expQuat(omega * (0.5 * dt));
    const Quat q_mid = (x.q * half).normalized();
    if (held.have) x.p += q_mid * held.v_I * dt;
    x.q = (q_mid * half).normalized();
    x.t = t_to;
  };
  MeasurementPtr next_dvl = dvl->next();
  auto dvlTime = [&](const MeasurementPtr& d) { return d->t + m.time_offset_dvl; };
  auto takeDvl = [&](const Vec3& w_now) {
    const auto* v = dynamic_cast<const DvlVelocity*>(next_dvl.get());
    if (v && v->valid && v->v.allFinite()) {
      held.v_I = R_ID * v->v - (w_now - gyro_bias).cross(m.imu_T_dvl.p);
      held.have = true;
      ++dr.dvl_valid;
    } else if (v) {
      ++dr.dvl_invalid;  // the last valid velocity stays held
    }
    next_dvl = dvl->next();
  };
  // Readings up to the first IMU sample: the latest is the velocity held from the start.
  while (next_dvl && dvlTime(next_dvl) <= x.t) takeDvl(cur.w);
  dr.poses.push_back(x);
  while (imu->next(nxt)) {
    omega = 0.5 * (cur.w + nxt.w) - gyro_bias;
    while (next_dvl && dvlTime(next_dvl) <= nxt.t) {
      advance(dvlTime(next_dvl));
      takeDvl(cur.w);
    }
    advance(nxt.t);
    cur = nxt;
    if (dr.depth_from_pressure) x.p.z() = z_port0 - (depth->at(x.t) - depth0) - (x.q * port_I).z();
    dr.poses.push_back(x);
  }
  return dr;
}

/// Final horizontal error at the last ground-truth pose inside the dead reckoning's span, and the
/// ground-truth distance travelled (3D path) from its start to there.
struct FinalError {
  double t = 0.0, horizontal = 0.0, distance = 0.0;
  double percent() const { return distance > 0.0 ? 100.0 * horizontal / distance : NAN; }
};

std::optional<FinalError> finalError(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est) {
  const double t0 = est.front().t, t1 = est.back().t;
  std::optional<StampedPose> prev = groundTruthAt(gt, t0);
  if (!prev) return std::nullopt;
  FinalError f;
  const StampedPose* last = nullptr;
  for (const StampedPose& g : gt) {
    if (g.t <= t0 || g.t > t1) continue;
    f.distance += (g.p - prev->p).norm();
    prev = g;
    last = &g;
  }
  if (!last) return std::nullopt;
  const std::optional<StampedPose> e = groundTruthAt(est, last->t);  // the estimate at that time
  if (!e) return std::nullopt;
  f.t = last->t;
  f.horizontal = (e->p - last->p).head<2>().norm();
  return f;
}

std::string summaryJson(const Source& src, const DeadReckoning& dr, const std::optional<FinalError>& f,
                        const std::optional<eval::EvalResult>& ate) {
  auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : std::string("null"); };
  std::string s = "{\n";
  s += fmt::format("  \"source\": {},\n", eval::jsonString(src.uri()));
  s += fmt::format("  \"poses\": {},\n  \"dvl_valid\": {},\n  \"dvl_invalid\": {},\n", dr.poses.size(), dr.dvl_valid,
                   dr.dvl_invalid);
  s += fmt::format("  \"depth\": \"{}\",\n", dr.depth_from_pressure ? "pressure" : "integrated");
  s += fmt::format("  \"attitude_from_groundtruth\": {},\n", dr.attitude_from_groundtruth ? "true" : "false");
  s += fmt::format("  \"final_horizontal_error_m\": {},\n", f ? num(f->horizontal) : "null");
  s += fmt::format("  \"distance_m\": {},\n", f ? num(f->distance) : "null");
  s += fmt::format("  \"final_horizontal_error_percent\": {},\n", f ? num(f->percent()) : "null");
  std::string a = ate ? eval::toJson(*ate) : std::string("null");
  while (!a.empty() && a.back() == '\n') a.pop_back();
  s += "  \"ate\": " + a + "\n}\n";
  return s;
}

}  // namespace

Command addDeadReckonCommand(CLI::App& app, GlobalOptions&) {
  auto o = std::make_shared<DeadReckonCli>();
  CLI::App* sub = app.add_subcommand(
      "deadreckon", "Dead-reckon a recording (gyro + DVL, depth from pressure): the baseline for real-data figures");
  sub->add_option("--data", o->data, "Dataset folder, PATH.bag, EuRoC folder (euroc:PATH) or synthetic: URI")
      ->required();
  sub->add_option("--out", o->out, "Trajectory file (TUM, the recording's clock like `dvio run --out`)");
  sub->add_option("--gyro-bias", o->gyro_bias, "Gyro bias subtracted from every sample (rad/s, x y z)")->expected(3);
  sub->add_option("--depth", o->depth,
                  "Depth from the pressure sensor, or integrated from the DVL; auto: pressure when there is a "
                  "pressure stream")
      ->check(CLI::IsMember({"auto", "pressure", "integrated"}))
      ->capture_default_str();
  addTopicsOptions(sub, o->topics);
  addAlignmentOptions(sub, o->align, o->align_window);
  addJsonOption(sub, o->json);
  return {sub, [o]() -> int {
    ConfigNode topics;
    SourcePtr src = openForTools(o->data, o->topics, topics);
    StreamedFile out;
    if (!o->out.empty()) out = StreamedFile(o->out, "trajectory file");  // an unwritable path fails now
    JsonOutput json(o->json);
    const bool has_pressure = src->has(mtype::kPressure);
    if (o->depth == "pressure" && !has_pressure)
      throw InputError(fmt::format("{}: --depth pressure, but the source has no pressure stream.", src->uri()));
    const Vec3 bias = o->gyro_bias.empty() ? Vec3::Zero() : Vec3(o->gyro_bias[0], o->gyro_bias[1], o->gyro_bias[2]);
    const std::vector<StampedPose> gt = src->groundtruth();
    const DeadReckoning dr = deadReckon(*src, gt, bias, o->depth != "integrated" && has_pressure);
    if (out.isOpen()) {
      out.line("# t x y z qx qy qz qw", false);
      for (const StampedPose& p : dr.poses) out.line(tumLine(p, src->meta().time_origin_ns));
      out.finish();
    }
    const std::optional<FinalError> f = gt.empty() ? std::nullopt : finalError(gt, dr.poses);
    std::optional<eval::EvalResult> ate;
    if (!gt.empty()) {
      eval::EvalOptions eo;
      eo.align = eval::parseAlignMode(o->align);
      eo.align_window = o->align_window;
      eo.gt_name = "ground truth of " + src->uri();
      eo.est_name = "dead reckoning";
      ate = eval::evaluate(gt, dr.poses, eo);
    }
    if (json.wanted()) json.write(summaryJson(*src, dr, f, ate));
    if (json.toStdout()) return 0;
    // Every line below is a figure of the dead reckoning, which --quiet keeps.
    std::cout << fmt::format(
        "dead reckoning of {} ({}): {} poses, {:.1f} s; DVL {} valid, {} invalid (held); depth {}; attitude at the "
        "start {}\n",
        src->uri(), src->kind(), dr.poses.size(), dr.poses.back().t - dr.poses.front().t, dr.dvl_valid,
        dr.dvl_invalid, dr.depth_from_pressure ? "from pressure" : "integrated",
        dr.attitude_from_groundtruth ? "from the ground truth"
                                     : "level from the accelerometer, yaw 0 (no ground truth)");
    if (f)
      std::cout << fmt::format("final horizontal error {:.2f} m of {:.0f} m ({:.2f} %)\n", f->horizontal, f->distance,
                               f->percent());
    else
      std::cout << "no ground truth over the run: no error figures\n";
    if (ate) std::cout << eval::formatTable(*ate);
    return 0;
  }};
}

}  // namespace dvio::app
