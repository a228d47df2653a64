#include "dvio/sim/scenario.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <set>

#include "dvio/error.hpp"
#include "dvio/runtime/yaml_section.hpp"

namespace dvio::sim {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

/// A map of the scenario: the one strict YAML reader (keys read are remembered, finish() rejects
/// the rest, did-you-mean included).
using Section = YamlSection;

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
  const ConfigNode* v = parent.raw(k);
  if (!v) return out;
  const std::string kp = parent.keyPath(k);
  if (v->kind != ConfigNode::Kind::Seq)
    throw InputError(fmt::format("{}: key '{}' should be a list of [start, end] windows.", v->where(), kp));
  for (const ConfigNode& e : v->seq) {
    const std::vector<double> w = parent.asNums(e, kp, 2);
    if (w[1] < w[0])
      throw InputError(fmt::format("{}: key '{}' has a window that ends ({}) before it starts ({}).", e.where(), kp,
                                   w[1], w[0]));
    out.push_back({w[0], w[1]});
  }
  return out;
}

std::vector<Hole> readHoles(Section& parent, const std::string& k, const std::vector<Hole>& def) {
  const ConfigNode* v = parent.raw(k);
  if (!v) return def;
  const std::string kp = parent.keyPath(k);
  if (v->kind != ConfigNode::Kind::Seq)
    throw InputError(fmt::format("{}: key '{}' should be a list of holes.", v->where(), kp));
  std::vector<Hole> out;
  for (size_t i = 0; i < v->seq.size(); ++i) {
    Section h(&v->seq[i], fmt::format("{}.{}", kp, i), parent.file());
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

/// One entry of `trajectory.plan`: `- hover: 10`, `- rise: 2`, `- transect: 50`, `- turn: 90`.
Maneuver readManeuver(const Section& parent, const ConfigNode& m, const std::string& ip) {
  if (!m.isMap() || m.map.size() != 1)
    throw InputError(fmt::format("{}: entry '{}' should be one 'maneuver: value' pair, e.g. '- hover: 10'.", m.where(),
                                 ip));
  const std::string& name = m.map.front().first;
  const ConfigNode& val = m.map.front().second;
  Maneuver man;
  man.yaml_line = m.line;
  const double x = parent.asNum(val, ip + "." + name);
  auto bad = [&](const std::string& what) {
    throw InputError(fmt::format("{}: maneuver '{}.{}' {} (it is {}).", val.where(), ip, name, what, x));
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
    throw InputError(fmt::format("{}: unknown maneuver '{}' in '{}' (known: hover, rise, transect, turn).", val.where(),
                                 name, ip));
  }
  man.value = x;
  return man;
}

std::vector<Maneuver> readPlan(Section& parent, const std::string& k, const std::vector<Maneuver>& def) {
  const ConfigNode* v = parent.raw(k);
  if (!v) return def;
  const std::string kp = parent.keyPath(k);
  if (v->kind != ConfigNode::Kind::Seq || v->seq.empty())
    throw InputError(fmt::format("{}: key '{}' should be a non-empty list of maneuvers (hover, rise, transect, turn).",
                                 v->where(), kp));
  std::vector<Maneuver> out;
  for (size_t i = 0; i < v->seq.size(); ++i) out.push_back(readManeuver(parent, v->seq[i], fmt::format("{}.{}", kp, i)));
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

/// The key path of a `key.path=value` override, split at the dots.
std::vector<std::string> overridePath(const std::string& spec) {
  const std::string key = spec.substr(0, spec.find('='));
  std::vector<std::string> parts;
  size_t s = 0;
  while (true) {
    const size_t d = key.find('.', s);
    parts.push_back(key.substr(s, d == std::string::npos ? std::string::npos : d - s));
    if (parts.back().empty()) throw UsageError(fmt::format("--set '{}': empty component in the key path.", spec));
    if (d == std::string::npos) break;
    s = d + 1;
  }
  return parts;
}

/// The scenario file with the `--set` overrides applied (on the YAML tree: they may add keys).
YAML::Node loadWithOverrides(const std::string& path, const std::vector<std::string>& overrides) {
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
    YAML::Node v;
    try {
      v = YAML::Load(spec.substr(eq + 1));
    } catch (const YAML::Exception& e) {
      throw UsageError(fmt::format("--set '{}': the value is not valid YAML ({}).", spec, e.msg));
    }
    setPath(root, overridePath(spec), 0, v, spec);
  }
  return root;
}

/// Names every value an override wrote by the override ("--set imu.rate=3"), for the messages.
void locateOverrides(ConfigNode& root, const std::vector<std::string>& overrides) {
  std::function<void(ConfigNode&, const std::string&)> mark = [&](ConfigNode& n, const std::string& spec) {
    n.file = "--set " + spec;
    n.line = 0;
    for (auto& kv : n.map) mark(kv.second, spec);
    for (auto& e : n.seq) mark(e, spec);
  };
  for (const std::string& spec : overrides) {
    ConfigNode* n = &root;
    for (const std::string& k : overridePath(spec)) {
      if (n && n->kind == ConfigNode::Kind::Seq) {
        char* end = nullptr;
        const unsigned long i = std::strtoul(k.c_str(), &end, 10);
        n = *end == '\0' && i < n->seq.size() ? &n->seq[i] : nullptr;
      } else {
        n = n ? n->find(k) : nullptr;
      }
    }
    if (n) mark(*n, spec);  // none: the override removed the key (`~`)
  }
}

constexpr auto kAny = Section::Bound::Any;
constexpr auto kPositive = Section::Bound::Positive;
constexpr auto kNonNegative = Section::Bound::NonNegative;

/// A seed: an integer that is not negative.
std::uint64_t readSeed(Section& s, const std::string& k, std::uint64_t def) {
  const std::int64_t seed = s.integer(k, static_cast<std::int64_t>(def));
  if (seed < 0) s.fail(k, "must not be negative");
  return static_cast<std::uint64_t>(seed);
}

void readEnvironment(Section s, ScenarioParams& p) {
  auto& env = p.environment;
  s.numbers({{"depth_at_start", &env.depth_at_start, kAny}, {"water_density", &env.water_density, kPositive},
             {"gravity", &env.gravity, kPositive}, {"atmosphere", &env.atmosphere, kNonNegative}});
  s.finish();
}

void readIce(Section s, ScenarioParams& p) {
  auto& ice = p.ice;
  s.numbers({{"draft", &ice.draft, kNonNegative}, {"undulation_amplitude", &ice.undulation_amplitude, kNonNegative},
             {"undulation_wavelength", &ice.undulation_wavelength, kPositive},
             {"roughness_amplitude", &ice.roughness_amplitude, kNonNegative},
             {"roughness_wavelength", &ice.roughness_wavelength, kPositive}});
  ice.seed = readSeed(s, "seed", ice.seed);
  ice.holes = readHoles(s, "holes", ice.holes);
  ice.texel = s.positive("texel", ice.texel);
  const std::int64_t ts = s.integer("texture_size", ice.texture_size);
  if (ts < 16 || ts > 16384 || (ts & (ts - 1)) != 0) s.fail("texture_size", "must be a power of two from 16 to 16384");
  ice.texture_size = static_cast<int>(ts);
  s.numbers({{"bubble_density", &ice.bubble_density, kNonNegative}, {"crack_density", &ice.crack_density, kNonNegative},
             {"brightness_variation", &ice.brightness_variation, kNonNegative},
             {"hole_albedo", &ice.hole_albedo, kNonNegative}});
  s.finish();
}

void readTrajectory(Section s, ScenarioParams& p) {
  auto& t = p.trajectory;
  s.numbers({{"speed", &t.speed, kPositive}, {"accel_time", &t.accel_time, kPositive},
             {"vertical_speed", &t.vertical_speed, kPositive}, {"turn_rate_deg", &t.turn_rate_deg, kPositive},
             {"motion_fade_in", &t.motion_fade_in, kNonNegative}, {"rest_at_start", &t.rest_at_start, kNonNegative}});
  t.roll = readSinusoid(s.sub("roll"), t.roll, true);
  t.pitch = readSinusoid(s.sub("pitch"), t.pitch, true);
  t.yaw = readSinusoid(s.sub("yaw"), t.yaw, true);
  t.sway = readSinusoid(s.sub("sway"), t.sway, false);
  t.heave = readSinusoid(s.sub("heave"), t.heave, false);
  t.plan = readPlan(s, "plan", t.plan);
  s.finish();
}

void readPoseFile(Section s, ScenarioParams& p) {
  p.pose_file.path = s.str("path", p.pose_file.path);
  s.numbers({{"knot_spacing", &p.pose_file.knot_spacing, kPositive},
             {"ice_clearance", &p.pose_file_ice_clearance, kPositive},
             {"max_blind_time", &p.pose_file_max_blind_time, kPositive}});
  s.finish();
}

void readImu(Section s, ScenarioParams& p) {
  auto& m = p.imu;
  s.numbers({{"rate", &m.rate, kPositive}, {"gyro_noise", &m.noise.gyro_noise, kNonNegative},
             {"accel_noise", &m.noise.accel_noise, kNonNegative}, {"gyro_walk", &m.noise.gyro_walk, kNonNegative},
             {"accel_walk", &m.noise.accel_walk, kNonNegative}, {"gyro_bias_sigma", &m.gyro_bias_sigma, kNonNegative},
             {"accel_bias_sigma", &m.accel_bias_sigma, kNonNegative}});
  s.finish();
}

void readDvl(Section s, ScenarioParams& p) {
  auto& d = p.dvl;
  s.numbers({{"rate", &d.rate, kPositive}, {"beam_angle_deg", &d.beam_angle_deg, kPositive}});
  if (d.beam_angle_deg >= 90.0) s.fail("beam_angle_deg", "must be below 90");
  s.numbers({{"beam_azimuth_deg", &d.beam_azimuth_deg, kAny}, {"velocity_sigma", &d.velocity_sigma, kNonNegative},
             {"range_sigma", &d.range_sigma, kNonNegative}, {"min_range", &d.min_range, kNonNegative},
             {"max_range", &d.max_range, kPositive}});
  if (d.max_range <= d.min_range) s.fail("max_range", "must exceed 'min_range'");
  s.numbers({{"scale", &d.scale, kPositive}, {"time_offset", &d.time_offset, kAny}});
  d.imu_T_dvl = readExtrinsic(s.sub("imu_T_dvl"), d.imu_T_dvl);
  s.finish();
}

void readPressure(Section s, ScenarioParams& p) {
  auto& r = p.pressure;
  s.numbers({{"rate", &r.rate, kPositive}, {"sigma", &r.sigma, kNonNegative}, {"time_offset", &r.time_offset, kAny}});
  r.dvl_T_pressure = readExtrinsic(s.sub("dvl_T_pressure"), r.dvl_T_pressure);
  s.finish();
}

void readIntrinsics(Section k, CameraModel& in) {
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

void readCamera(Section s, ScenarioParams& p) {
  auto& c = p.camera;
  c.mode = s.str("mode", c.mode, {"features", "render", "none"});
  s.numbers({{"rate", &c.sim.rate, kPositive}, {"time_offset", &c.time_offset, kAny}});
  // The lens model of the intrinsics below (camera_model.hpp); the same names as meta.yaml's camera.model.
  c.intrinsics.model =
      *cameraModelFromName(s.str("model", toString(c.intrinsics.model), {"pinhole-radtan", "pinhole-equidistant"}));
  readIntrinsics(s.sub("intrinsics"), c.intrinsics);
  c.imu_T_cam = readExtrinsic(s.sub("imu_T_cam"), c.imu_T_cam);
  s.numbers({{"pixel_noise", &c.sim.pixel_noise, kNonNegative}, {"image_noise", &c.sim.image_noise, kNonNegative},
             {"falloff", &c.sim.falloff, kNonNegative}, {"gain", &c.sim.gain, kPositive},
             {"ambient", &c.sim.ambient, kNonNegative}, {"reference_range", &c.sim.reference_range, kPositive},
             {"landmark_margin", &c.landmark_margin, kNonNegative}, {"exposure", &c.sim.exposure, kNonNegative}});
  const std::int64_t bs = s.integer("blur_samples", c.sim.blur_samples);
  if (bs < 0 || bs > 64) s.fail("blur_samples", "must be between 0 and 64");
  c.sim.blur_samples = static_cast<int>(bs);
  s.numbers({{"landmark_density", &c.sim.landmark_density, kPositive}, {"max_range", &c.sim.max_range, kPositive}});
  c.world_seed = readSeed(s, "world_seed", c.world_seed);
  s.finish();
}

void readGroundtruth(Section s, ScenarioParams& p) {
  p.groundtruth_rate = s.positive("rate", p.groundtruth_rate);
  s.finish();
}

void readDropouts(Section s, ScenarioParams& p) {
  p.dropouts.imu = readWindows(s, "imu");
  p.dropouts.dvl = readWindows(s, "dvl");
  p.dropouts.pressure = readWindows(s, "pressure");
  p.dropouts.camera = readWindows(s, "camera");
  s.finish();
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
  ConfigNode tree = configNodeFromYaml(loadWithOverrides(path, overrides), path);
  locateOverrides(tree, overrides);
  ScenarioParams p;
  p.source = path;
  Section top(&tree, "", path);
  p.name = top.str("name", p.name);
  p.seed = readSeed(top, "seed", p.seed);
  p.duration = top.nonNegative("duration", p.duration);
  const bool noise = top.flag("noise", true);
  readEnvironment(top.sub("environment"), p);
  readIce(top.sub("ice"), p);
  readTrajectory(top.sub("trajectory"), p);
  readPoseFile(top.sub("pose_file"), p);
  readImu(top.sub("imu"), p);
  readDvl(top.sub("dvl"), p);
  readPressure(top.sub("pressure"), p);
  readCamera(top.sub("camera"), p);
  readGroundtruth(top.sub("groundtruth"), p);
  readDropouts(top.sub("dropouts"), p);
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
