#include "dvio/sim/scenario.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "dvio/error.hpp"

namespace dvio::sim {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

/// Where a scenario key came from: the file and line, or the --set override that wrote it.
struct Context {
  std::string file;
  std::vector<std::pair<std::string, std::string>> overrides;  ///< (key path, full spec)

  std::string where(const YAML::Node& n, const std::string& key_path) const {
    for (const auto& o : overrides)
      if (key_path == o.first || key_path.rfind(o.first + ".", 0) == 0) return "--set " + o.second;
    const YAML::Mark m = n.Mark();
    if (m.is_null()) return file;
    return fmt::format("{}:{}", file, m.line + 1);
  }
};

/// A map of the scenario with strict keys: every key read is remembered, finish() rejects the rest.
class Section {
 public:
  Section(const YAML::Node& n, std::string path, const Context& ctx) : n_(n), path_(std::move(path)), ctx_(&ctx) {
    if (n_ && !n_.IsNull() && !n_.IsMap())
      throw InputError(fmt::format("{}: '{}' should be a map of keys.", ctx_->where(n_, path_), path_));
  }

  std::string keyPath(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }

  YAML::Node raw(const std::string& k) {
    known_.insert(k);
    if (!n_ || !n_.IsMap()) return YAML::Node();
    const YAML::Node& cn = n_;  // const lookup: never inserts the key
    return cn[k];
  }
  bool has(const std::string& k) {
    const YAML::Node v = raw(k);
    return v && !v.IsNull();
  }

  double num(const std::string& k, double def) {
    const YAML::Node v = raw(k);
    if (!v || v.IsNull()) return def;
    return asNum(v, keyPath(k));
  }
  double positive(const std::string& k, double def) {
    const double x = num(k, def);
    if (!(x > 0.0)) fail(k, fmt::format("must be positive (it is {})", x));
    return x;
  }
  double nonNegative(const std::string& k, double def) {
    const double x = num(k, def);
    if (!(x >= 0.0)) fail(k, fmt::format("must not be negative (it is {})", x));
    return x;
  }
  std::int64_t integer(const std::string& k, std::int64_t def) {
    const YAML::Node v = raw(k);
    if (!v || v.IsNull()) return def;
    if (!v.IsScalar()) fail(k, "should be an integer");
    try {
      return v.as<std::int64_t>();
    } catch (const YAML::Exception&) {
      fail(k, fmt::format("should be an integer but is '{}'", v.Scalar()));
    }
    return def;
  }
  bool flag(const std::string& k, bool def) {
    const YAML::Node v = raw(k);
    if (!v || v.IsNull()) return def;
    if (v.IsScalar()) {
      const std::string s = v.Scalar();
      if (s == "1") return true;
      if (s == "0") return false;
      try {
        return v.as<bool>();
      } catch (const YAML::Exception&) {
      }
    }
    fail(k, fmt::format("should be true or false but is '{}'", v.IsScalar() ? v.Scalar() : "not a scalar"));
    return def;
  }
  std::string str(const std::string& k, const std::string& def, const std::vector<std::string>& choices = {}) {
    const YAML::Node v = raw(k);
    if (!v || v.IsNull()) return def;
    if (!v.IsScalar()) fail(k, "should be a string");
    const std::string s = v.Scalar();
    if (!choices.empty() && std::find(choices.begin(), choices.end(), s) == choices.end())
      fail(k, fmt::format("should be one of {} but is '{}'", fmt::join(choices, ", "), s));
    return s;
  }
  std::vector<double> nums(const std::string& k, const std::vector<double>& def, int size = -1) {
    const YAML::Node v = raw(k);
    if (!v || v.IsNull()) return def;
    return asNums(v, keyPath(k), size);
  }
  Section sub(const std::string& k) { return Section(raw(k), keyPath(k), *ctx_); }

  [[noreturn]] void fail(const std::string& k, const std::string& what) const {
    const YAML::Node v = n_ && n_.IsMap() ? n_[k] : n_;
    throw InputError(fmt::format("{}: key '{}' {}.", ctx_->where(v ? v : n_, keyPath(k)), keyPath(k), what));
  }

  void finish() const {
    if (!n_ || !n_.IsMap()) return;
    for (auto it = n_.begin(); it != n_.end(); ++it) {
      const std::string k = it->first.Scalar();
      if (!known_.count(k))
        throw InputError(fmt::format("{}: unknown key '{}' (known keys{}: {}).", ctx_->where(it->first, keyPath(k)),
                                     keyPath(k), path_.empty() ? "" : " of '" + path_ + "'",
                                     fmt::join(known_, ", ")));
    }
  }

  double asNum(const YAML::Node& v, const std::string& kp) const {
    if (v.IsScalar()) {
      try {
        const double x = v.as<double>();
        if (std::isfinite(x)) return x;
      } catch (const YAML::Exception&) {
      }
    }
    throw InputError(fmt::format("{}: key '{}' should be a finite number but is '{}'.", ctx_->where(v, kp), kp,
                                 v.IsScalar() ? v.Scalar() : std::string("not a scalar")));
  }
  std::vector<double> asNums(const YAML::Node& v, const std::string& kp, int size) const {
    if (!v.IsSequence())
      throw InputError(fmt::format("{}: key '{}' should be a list of numbers.", ctx_->where(v, kp), kp));
    std::vector<double> out;
    for (size_t i = 0; i < v.size(); ++i) out.push_back(asNum(v[i], kp));
    if (size >= 0 && static_cast<int>(out.size()) != size)
      throw InputError(fmt::format("{}: key '{}' should have {} numbers but has {}.", ctx_->where(v, kp), kp, size,
                                   out.size()));
    return out;
  }
  const Context& ctx() const { return *ctx_; }
  const YAML::Node& node() const { return n_; }
  const std::string& path() const { return path_; }

 private:
  YAML::Node n_;
  std::string path_;
  const Context* ctx_;
  std::set<std::string> known_;
};

Extrinsic readExtrinsic(Section s, const Extrinsic& def) {
  Extrinsic e = def;
  const std::vector<double> p = s.nums("p", {def.p.x(), def.p.y(), def.p.z()}, 3);
  e.p = Vec3(p[0], p[1], p[2]);
  const bool has_rpy = s.has("rpy_deg"), has_q = s.has("q");
  if (has_rpy && has_q) s.fail("q", "cannot be given together with 'rpy_deg'");
  if (has_rpy) {
    const std::vector<double> r = s.nums("rpy_deg", {}, 3);
    e.q = Quat(rotationFromRpy(r[0] * kDeg, r[1] * kDeg, r[2] * kDeg));
  } else if (has_q) {
    const std::vector<double> q = s.nums("q", {}, 4);
    const Quat qq(q[3], q[0], q[1], q[2]);
    if (std::abs(qq.norm() - 1.0) > 1e-3) s.fail("q", fmt::format("should be a unit quaternion [x, y, z, w] (norm {})", qq.norm()));
    e.q = qq.normalized();
  }
  s.finish();
  return e;
}

Sinusoid readSinusoid(Section s, const Sinusoid& def, bool angle) {
  Sinusoid w = def;
  if (angle)
    w.amplitude = s.nonNegative("amplitude_deg", def.amplitude / kDeg) * kDeg;
  else
    w.amplitude = s.nonNegative("amplitude", def.amplitude);
  w.period = s.positive("period", def.period);
  w.phase = s.num("phase_deg", def.phase / kDeg) * kDeg;
  s.finish();
  return w;
}

std::vector<TimeWindow> readWindows(Section& parent, const std::string& k) {
  std::vector<TimeWindow> out;
  const YAML::Node v = parent.raw(k);
  if (!v || v.IsNull()) return out;
  const std::string kp = parent.keyPath(k);
  if (!v.IsSequence())
    throw InputError(fmt::format("{}: key '{}' should be a list of [start, end] windows.", parent.ctx().where(v, kp), kp));
  for (size_t i = 0; i < v.size(); ++i) {
    const std::vector<double> w = parent.asNums(v[i], kp, 2);
    if (w[1] < w[0])
      throw InputError(fmt::format("{}: key '{}' has a window that ends ({}) before it starts ({}).",
                                   parent.ctx().where(v[i], kp), kp, w[1], w[0]));
    out.push_back({w[0], w[1]});
  }
  return out;
}

std::vector<Hole> readHoles(Section& parent, const std::string& k, const std::vector<Hole>& def) {
  const YAML::Node v = parent.raw(k);
  if (!v || v.IsNull()) return def;
  const std::string kp = parent.keyPath(k);
  if (!v.IsSequence())
    throw InputError(fmt::format("{}: key '{}' should be a list of holes.", parent.ctx().where(v, kp), kp));
  std::vector<Hole> out;
  for (size_t i = 0; i < v.size(); ++i) {
    Section h(v[i], fmt::format("{}.{}", kp, i), parent.ctx());
    Hole hole;
    hole.x = h.num("x", 0.0);
    hole.y = h.num("y", 0.0);
    const bool has_size = h.has("size"), has_d = h.has("diameter");
    if (has_size == has_d) h.fail("size", "or 'diameter' must be given (exactly one of them)");
    if (has_size) {
      const std::vector<double> s = h.nums("size", {}, 2);
      if (!(s[0] > 0.0 && s[1] > 0.0)) h.fail("size", "must be positive");
      hole.half_x = 0.5 * s[0];
      hole.half_y = 0.5 * s[1];
      hole.round = false;
    } else {
      const double d = h.positive("diameter", 0.25);
      hole.half_x = hole.half_y = 0.5 * d;
      hole.round = true;
    }
    h.finish();
    out.push_back(hole);
  }
  return out;
}

std::vector<Maneuver> readPlan(Section& parent, const std::string& k, const std::vector<Maneuver>& def) {
  const YAML::Node v = parent.raw(k);
  if (!v || v.IsNull()) return def;
  const std::string kp = parent.keyPath(k);
  const Context& ctx = parent.ctx();
  if (!v.IsSequence() || v.size() == 0)
    throw InputError(fmt::format("{}: key '{}' should be a non-empty list of maneuvers (hover, rise, transect, turn).",
                                 ctx.where(v, kp), kp));
  std::vector<Maneuver> out;
  for (size_t i = 0; i < v.size(); ++i) {
    const YAML::Node m = v[i];
    const std::string ip = fmt::format("{}.{}", kp, i);
    if (!m.IsMap() || m.size() != 1)
      throw InputError(fmt::format("{}: entry '{}' should be one 'maneuver: value' pair, e.g. '- hover: 10'.",
                                   ctx.where(m, ip), ip));
    const std::string name = m.begin()->first.Scalar();
    const YAML::Node val = m.begin()->second;
    Maneuver man;
    const int line = m.Mark().is_null() ? 0 : m.Mark().line + 1;
    man.yaml_line = line;
    const double x = parent.asNum(val, ip + "." + name);
    auto bad = [&](const std::string& what) {
      throw InputError(fmt::format("{}: maneuver '{}.{}' {} (it is {}).", ctx.where(val, ip), ip, name, what, x));
    };
    if (name == "hover") {
      man.kind = Maneuver::Kind::Hover;
      if (!(x > 0.0)) bad("needs a positive duration in s");
    } else if (name == "rise") {
      man.kind = Maneuver::Kind::Rise;
      if (x == 0.0) bad("needs a non-zero height in m (+ up)");
    } else if (name == "transect") {
      man.kind = Maneuver::Kind::Transect;
      if (!(x > 0.0)) bad("needs a positive length in m");
    } else if (name == "turn") {
      man.kind = Maneuver::Kind::Turn;
      if (x == 0.0) bad("needs a non-zero angle in degrees (+ left)");
    } else {
      throw InputError(fmt::format("{}: unknown maneuver '{}' in '{}' (known: hover, rise, transect, turn).",
                                   ctx.where(m.begin()->first, ip), name, ip));
    }
    man.value = x;
    out.push_back(man);
  }
  return out;
}

void setPath(YAML::Node node, const std::vector<std::string>& parts, size_t i, const YAML::Node& value,
             const std::string& spec) {
  const std::string& k = parts[i];
  const bool last = i + 1 == parts.size();
  if (node.IsSequence()) {
    char* end = nullptr;
    const long idx = std::strtol(k.c_str(), &end, 10);
    if (end == k.c_str() || *end != '\0' || idx < 0 || static_cast<size_t>(idx) >= node.size())
      throw UsageError(fmt::format("--set {}: '{}' is not an index of a list of {} entries.", spec, k, node.size()));
    if (last) {
      if (value.IsNull()) throw UsageError(fmt::format("--set {}: list entries cannot be removed.", spec));
      node[static_cast<size_t>(idx)] = value;
    } else {
      setPath(node[static_cast<size_t>(idx)], parts, i + 1, value, spec);
    }
    return;
  }
  if (!node.IsMap() && !node.IsNull())
    throw UsageError(fmt::format("--set {}: '{}' cannot hold keys (it is a value).", spec,
                                 fmt::join(parts.begin(), parts.begin() + static_cast<long>(i), ".")));
  if (last) {
    if (value.IsNull())
      node.remove(k);
    else
      node[k] = value;
    return;
  }
  if (!node[k] || node[k].IsNull()) node[k] = YAML::Node(YAML::NodeType::Map);
  setPath(node[k], parts, i + 1, value, spec);
}

}  // namespace

void makeNoiseFree(ScenarioParams& p) {
  p.imu.noise.gyro_noise = p.imu.noise.accel_noise = 0.0;
  p.imu.noise.gyro_walk = p.imu.noise.accel_walk = 0.0;
  p.imu.gyro_bias_sigma = p.imu.accel_bias_sigma = 0.0;
  p.dvl.velocity_sigma = p.dvl.range_sigma = 0.0;
  p.pressure.sigma = 0.0;
  p.camera.sim.pixel_noise = 0.0;
  p.camera.sim.image_noise = 0.0;
  p.noise = false;
}

ScenarioParams loadScenario(const std::string& path, const std::vector<std::string>& overrides) {
  Context ctx;
  ctx.file = path;
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path + ": cannot open the scenario file.");
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("{}:{}: not valid YAML: {}.", path, e.mark.line + 1, e.msg));
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) throw InputError(path + ": a scenario file should be a map of keys.");

  for (const std::string& spec : overrides) {
    const size_t eq = spec.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError(fmt::format("--set '{}': expected key.path=value.", spec));
    const std::string key = spec.substr(0, eq), value = spec.substr(eq + 1);
    std::vector<std::string> parts;
    size_t s = 0;
    while (true) {
      const size_t d = key.find('.', s);
      parts.push_back(key.substr(s, d == std::string::npos ? std::string::npos : d - s));
      if (parts.back().empty()) throw UsageError(fmt::format("--set '{}': empty component in the key path.", spec));
      if (d == std::string::npos) break;
      s = d + 1;
    }
    YAML::Node v;
    try {
      v = YAML::Load(value);
    } catch (const YAML::Exception& e) {
      throw UsageError(fmt::format("--set '{}': the value is not valid YAML ({}).", spec, e.msg));
    }
    setPath(root, parts, 0, v, spec);
    ctx.overrides.emplace_back(key, spec);
  }

  ScenarioParams p;
  p.source = path;
  Section top(root, "", ctx);
  p.name = top.str("name", p.name);
  {
    const std::int64_t seed = top.integer("seed", static_cast<std::int64_t>(p.seed));
    if (seed < 0) top.fail("seed", "must not be negative");
    p.seed = static_cast<std::uint64_t>(seed);
  }
  p.duration = top.nonNegative("duration", p.duration);
  const bool noise = top.flag("noise", true);

  {
    Section e = top.sub("environment");
    auto& env = p.environment;
    env.depth_at_start = e.num("depth_at_start", env.depth_at_start);
    env.water_density = e.positive("water_density", env.water_density);
    env.gravity = e.positive("gravity", env.gravity);
    env.atmosphere = e.nonNegative("atmosphere", env.atmosphere);
    e.finish();
  }
  {
    Section s = top.sub("ice");
    auto& ice = p.ice;
    ice.draft = s.nonNegative("draft", ice.draft);
    ice.undulation_amplitude = s.nonNegative("undulation_amplitude", ice.undulation_amplitude);
    ice.undulation_wavelength = s.positive("undulation_wavelength", ice.undulation_wavelength);
    ice.roughness_amplitude = s.nonNegative("roughness_amplitude", ice.roughness_amplitude);
    ice.roughness_wavelength = s.positive("roughness_wavelength", ice.roughness_wavelength);
    const std::int64_t seed = s.integer("seed", static_cast<std::int64_t>(ice.seed));
    if (seed < 0) s.fail("seed", "must not be negative");
    ice.seed = static_cast<std::uint64_t>(seed);
    ice.holes = readHoles(s, "holes", ice.holes);
    ice.texel = s.positive("texel", ice.texel);
    const std::int64_t ts = s.integer("texture_size", ice.texture_size);
    if (ts < 16 || ts > 16384 || (ts & (ts - 1)) != 0) s.fail("texture_size", "must be a power of two from 16 to 16384");
    ice.texture_size = static_cast<int>(ts);
    ice.bubble_density = s.nonNegative("bubble_density", ice.bubble_density);
    ice.crack_density = s.nonNegative("crack_density", ice.crack_density);
    ice.brightness_variation = s.nonNegative("brightness_variation", ice.brightness_variation);
    ice.hole_albedo = s.nonNegative("hole_albedo", ice.hole_albedo);
    s.finish();
  }
  {
    Section s = top.sub("trajectory");
    auto& t = p.trajectory;
    t.speed = s.positive("speed", t.speed);
    t.accel_time = s.positive("accel_time", t.accel_time);
    t.vertical_speed = s.positive("vertical_speed", t.vertical_speed);
    t.turn_rate_deg = s.positive("turn_rate_deg", t.turn_rate_deg);
    t.motion_fade_in = s.nonNegative("motion_fade_in", t.motion_fade_in);
    t.rest_at_start = s.nonNegative("rest_at_start", t.rest_at_start);
    t.roll = readSinusoid(s.sub("roll"), t.roll, true);
    t.pitch = readSinusoid(s.sub("pitch"), t.pitch, true);
    t.yaw = readSinusoid(s.sub("yaw"), t.yaw, true);
    t.sway = readSinusoid(s.sub("sway"), t.sway, false);
    t.heave = readSinusoid(s.sub("heave"), t.heave, false);
    t.plan = readPlan(s, "plan", t.plan);
    s.finish();
  }
  {
    Section s = top.sub("pose_file");
    p.pose_file.path = s.str("path", p.pose_file.path);
    p.pose_file.knot_spacing = s.positive("knot_spacing", p.pose_file.knot_spacing);
    p.pose_file_ice_clearance = s.positive("ice_clearance", p.pose_file_ice_clearance);
    p.pose_file_max_blind_time = s.positive("max_blind_time", p.pose_file_max_blind_time);
    s.finish();
  }
  {
    Section s = top.sub("imu");
    auto& m = p.imu;
    m.rate = s.positive("rate", m.rate);
    m.noise.gyro_noise = s.nonNegative("gyro_noise", m.noise.gyro_noise);
    m.noise.accel_noise = s.nonNegative("accel_noise", m.noise.accel_noise);
    m.noise.gyro_walk = s.nonNegative("gyro_walk", m.noise.gyro_walk);
    m.noise.accel_walk = s.nonNegative("accel_walk", m.noise.accel_walk);
    m.gyro_bias_sigma = s.nonNegative("gyro_bias_sigma", m.gyro_bias_sigma);
    m.accel_bias_sigma = s.nonNegative("accel_bias_sigma", m.accel_bias_sigma);
    s.finish();
  }
  {
    Section s = top.sub("dvl");
    auto& d = p.dvl;
    d.rate = s.positive("rate", d.rate);
    d.beam_angle_deg = s.positive("beam_angle_deg", d.beam_angle_deg);
    if (d.beam_angle_deg >= 90.0) s.fail("beam_angle_deg", "must be below 90");
    d.beam_azimuth_deg = s.num("beam_azimuth_deg", d.beam_azimuth_deg);
    d.velocity_sigma = s.nonNegative("velocity_sigma", d.velocity_sigma);
    d.range_sigma = s.nonNegative("range_sigma", d.range_sigma);
    d.min_range = s.nonNegative("min_range", d.min_range);
    d.max_range = s.positive("max_range", d.max_range);
    if (d.max_range <= d.min_range) s.fail("max_range", "must exceed 'min_range'");
    d.scale = s.positive("scale", d.scale);
    d.time_offset = s.num("time_offset", d.time_offset);
    d.imu_T_dvl = readExtrinsic(s.sub("imu_T_dvl"), d.imu_T_dvl);
    s.finish();
  }
  {
    Section s = top.sub("pressure");
    auto& r = p.pressure;
    r.rate = s.positive("rate", r.rate);
    r.sigma = s.nonNegative("sigma", r.sigma);
    r.time_offset = s.num("time_offset", r.time_offset);
    r.dvl_T_pressure = readExtrinsic(s.sub("dvl_T_pressure"), r.dvl_T_pressure);
    s.finish();
  }
  {
    Section s = top.sub("camera");
    auto& c = p.camera;
    c.mode = s.str("mode", c.mode, {"features", "render", "none"});
    c.sim.rate = s.positive("rate", c.sim.rate);
    c.time_offset = s.num("time_offset", c.time_offset);
    // The lens model of the intrinsics below (camera_model.hpp); the same names as meta.yaml's camera.model.
    c.intrinsics.model =
        *cameraModelFromName(s.str("model", toString(c.intrinsics.model), {"pinhole-radtan", "pinhole-equidistant"}));
    {
      Section k = s.sub("intrinsics");
      auto& in = c.intrinsics;
      const std::int64_t w = k.integer("width", in.width), h = k.integer("height", in.height);
      if (w <= 0 || h <= 0 || w > 20000 || h > 20000) k.fail("width", "and 'height' must be positive image sizes");
      in.width = static_cast<int>(w);
      in.height = static_cast<int>(h);
      in.fx = k.positive("fx", in.fx);
      in.fy = k.positive("fy", in.fy);
      in.cx = k.num("cx", in.cx);
      in.cy = k.num("cy", in.cy);
      const std::vector<double> d = k.nums("distortion", {in.dist[0], in.dist[1], in.dist[2], in.dist[3]}, 4);
      for (size_t i = 0; i < 4; ++i) in.dist[i] = d[i];
      k.finish();
    }
    c.imu_T_cam = readExtrinsic(s.sub("imu_T_cam"), c.imu_T_cam);
    c.sim.pixel_noise = s.nonNegative("pixel_noise", c.sim.pixel_noise);
    c.sim.image_noise = s.nonNegative("image_noise", c.sim.image_noise);
    c.sim.falloff = s.nonNegative("falloff", c.sim.falloff);
    c.sim.gain = s.positive("gain", c.sim.gain);
    c.sim.ambient = s.nonNegative("ambient", c.sim.ambient);
    c.sim.reference_range = s.positive("reference_range", c.sim.reference_range);
    c.landmark_margin = s.nonNegative("landmark_margin", c.landmark_margin);
    c.sim.exposure = s.nonNegative("exposure", c.sim.exposure);
    const std::int64_t bs = s.integer("blur_samples", c.sim.blur_samples);
    if (bs < 0 || bs > 64) s.fail("blur_samples", "must be between 0 and 64");
    c.sim.blur_samples = static_cast<int>(bs);
    c.sim.landmark_density = s.positive("landmark_density", c.sim.landmark_density);
    c.sim.max_range = s.positive("max_range", c.sim.max_range);
    const std::int64_t ws = s.integer("world_seed", static_cast<std::int64_t>(c.world_seed));
    if (ws < 0) s.fail("world_seed", "must not be negative");
    c.world_seed = static_cast<std::uint64_t>(ws);
    s.finish();
  }
  {
    Section s = top.sub("groundtruth");
    p.groundtruth_rate = s.positive("rate", p.groundtruth_rate);
    s.finish();
  }
  {
    Section s = top.sub("dropouts");
    p.dropouts.imu = readWindows(s, "imu");
    p.dropouts.dvl = readWindows(s, "dvl");
    p.dropouts.pressure = readWindows(s, "pressure");
    p.dropouts.camera = readWindows(s, "camera");
    s.finish();
  }
  top.finish();
  if (p.trajectory.plan.empty() && p.pose_file.path.empty())
    throw InputError(path + ": the scenario needs a 'trajectory.plan' (or a 'pose_file.path').");
  if (!noise) makeNoiseFree(p);
  return p;
}

std::string resolveScenario(const std::string& name_or_path, const std::vector<std::string>& dirs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const bool looks_like_path = name_or_path.find('/') != std::string::npos ||
                               (name_or_path.size() > 5 && (name_or_path.rfind(".yaml") == name_or_path.size() - 5)) ||
                               (name_or_path.size() > 4 && (name_or_path.rfind(".yml") == name_or_path.size() - 4));
  if (looks_like_path || fs::is_regular_file(name_or_path, ec)) {
    if (fs::is_regular_file(name_or_path, ec)) return name_or_path;
    throw UsageError(fmt::format("scenario file '{}' does not exist.", name_or_path));
  }
  for (const std::string& d : dirs) {
    if (d.empty()) continue;
    const fs::path f = fs::path(d) / (name_or_path + ".yaml");
    if (fs::is_regular_file(f, ec)) return f.string();
  }
  throw UsageError(fmt::format("no scenario named '{}' (looked for {}.yaml in: {}).", name_or_path, name_or_path,
                               dirs.empty() ? std::string("no folders") : fmt::format("{}", fmt::join(dirs, ", "))));
}

}  // namespace dvio::sim
