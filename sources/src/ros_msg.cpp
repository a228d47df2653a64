// Dynamic ROS1 message decoding from stored definitions (ros_msg.hpp).
#include "ros_msg.hpp"

#include <fmt/format.h>

#include <array>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace dvio::sources::ros {

namespace {

const std::map<std::string, int>& builtinSizes() {
  // Size in bytes; 0: string; -1: time/duration (8 bytes, two uint32).
  static const std::map<std::string, int> m = {
      {"bool", 1},   {"int8", 1},    {"uint8", 1},   {"byte", 1},   {"char", 1},    {"int16", 2},   {"uint16", 2},
      {"int32", 4},  {"uint32", 4},  {"int64", 8},   {"uint64", 8}, {"float32", 4}, {"float64", 8}, {"string", 0},
      {"time", -1},  {"duration", -1}};
  return m;
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

std::string packageOf(const std::string& type) {
  const size_t slash = type.find('/');
  return slash == std::string::npos ? std::string() : type.substr(0, slash);
}

/// Resolves a field's type name as ROS does: builtins stay, "Header" is std_msgs/Header, a bare name
/// is in the package of the type that uses it.
std::string resolve(const std::string& t, const std::string& owner) {
  if (builtinSizes().count(t)) return t;
  if (t == "Header") return "std_msgs/Header";
  if (t.find('/') != std::string::npos) return t;
  return packageOf(owner) + "/" + t;
}

MsgType parseType(const std::string& name, const std::vector<std::pair<int, std::string>>& lines) {
  MsgType mt;
  mt.name = name;
  for (const auto& [no, raw] : lines) {
    std::string line = raw;
    const size_t hash = line.find('#');
    // A '#' inside a string constant is kept by ROS; constants are skipped here anyway.
    if (hash != std::string::npos) line = line.substr(0, hash);
    line = trim(line);
    if (line.empty()) continue;
    std::istringstream ss(line);
    std::string type, fname;
    ss >> type >> fname;
    if (fname.empty()) throw std::runtime_error(fmt::format("line {} of the definition of {}: '{}' has no field name", no, name, raw));
    if (fname.find('=') != std::string::npos || line.find('=') != std::string::npos) continue;  // a constant
    Field f;
    f.name = fname;
    const size_t br = type.find('[');
    if (br != std::string::npos) {
      f.array = true;
      const std::string n = type.substr(br + 1, type.size() - br - 2);
      f.fixed = n.empty() ? -1 : std::stol(n);
      type = type.substr(0, br);
    }
    f.builtin = builtinSizes().count(type) > 0;
    f.type = resolve(type, name);
    mt.fields.push_back(f);
  }
  return mt;
}

struct Reader {
  const std::uint8_t* p;
  std::size_t n, at = 0;
  const std::uint8_t* take(std::size_t k, const std::string& what) {
    if (k > n - at) throw std::runtime_error(fmt::format("the message ends early (reading {} at byte {} of {})", what, at, n));
    const std::uint8_t* q = p + at;
    at += k;
    return q;
  }
  template <class T>
  T get(const std::string& what) {
    T v;
    std::memcpy(&v, take(sizeof(T), what), sizeof(T));
    return v;
  }
};

void decodeBuiltin(const std::string& type, Reader& r, const std::string& path, Message& out) {
  Value v;
  if (type == "float64") {
    v.num = r.get<double>(path);
  } else if (type == "float32") {
    v.num = r.get<float>(path);
  } else if (type == "string") {
    const std::uint32_t len = r.get<std::uint32_t>(path);
    const std::uint8_t* s = r.take(len, path);
    v.kind = Value::String;
    v.str.assign(reinterpret_cast<const char*>(s), len);
  } else if (type == "time" || type == "duration") {
    const std::uint32_t sec = r.get<std::uint32_t>(path), nsec = r.get<std::uint32_t>(path);
    v.kind = Value::Time;
    v.i = type == "time" ? static_cast<std::int64_t>(sec) * 1000000000 + nsec
                         : static_cast<std::int64_t>(static_cast<std::int32_t>(sec)) * 1000000000 +
                               static_cast<std::int32_t>(nsec);
  } else {
    v.kind = Value::Integer;
    if (type == "bool" || type == "uint8" || type == "char") v.i = r.get<std::uint8_t>(path);
    else if (type == "int8" || type == "byte") v.i = r.get<std::int8_t>(path);
    else if (type == "int16") v.i = r.get<std::int16_t>(path);
    else if (type == "uint16") v.i = r.get<std::uint16_t>(path);
    else if (type == "int32") v.i = r.get<std::int32_t>(path);
    else if (type == "uint32") v.i = r.get<std::uint32_t>(path);
    else if (type == "int64") v.i = r.get<std::int64_t>(path);
    else if (type == "uint64") v.i = static_cast<std::int64_t>(r.get<std::uint64_t>(path));
    else throw std::runtime_error("unknown builtin type " + type);
  }
  out.values_[path] = std::move(v);
}

void decodeType(const Schema& s, const std::string& type, Reader& r, const std::string& prefix, Message& out,
                int depth) {
  if (depth > 32) throw std::runtime_error("the message definition nests too deep (a cycle?)");
  const MsgType* mt = s.find(type);
  if (!mt) throw std::runtime_error(fmt::format("the definition does not define type {}", type));
  for (const Field& f : mt->fields) {
    const std::string path = prefix.empty() ? f.name : prefix + "." + f.name;
    if (!f.array) {
      if (f.builtin) decodeBuiltin(f.type, r, path, out);
      else decodeType(s, f.type, r, path, out, depth + 1);
      continue;
    }
    std::size_t count = f.fixed >= 0 ? static_cast<std::size_t>(f.fixed) : r.get<std::uint32_t>(path + "[]");
    Value c;
    c.kind = Value::Integer;
    c.i = static_cast<std::int64_t>(count);
    out.values_[path + "[]"] = c;
    if (f.builtin && (f.type == "uint8" || f.type == "int8" || f.type == "char" || f.type == "byte")) {
      Value b;
      b.kind = Value::Bytes;
      b.i = static_cast<std::int64_t>(r.at);
      b.size = count;
      r.take(count, path);
      out.values_[path] = b;
      continue;
    }
    // A length the rest of the message cannot hold is a corrupt message, not an allocation.
    if (count > r.n - r.at) throw std::runtime_error(fmt::format("array '{}' claims {} elements in a {}-byte message", path, count, r.n));
    for (std::size_t i = 0; i < count; ++i) {
      const std::string ep = fmt::format("{}[{}]", path, i);
      if (f.builtin) decodeBuiltin(f.type, r, ep, out);
      else decodeType(s, f.type, r, ep, out, depth + 1);
    }
  }
}

}  // namespace

Schema::Schema(const std::string& type, const std::string& definition) : main_(type) {
  std::istringstream in(definition);
  std::string line, current = type;
  std::vector<std::pair<int, std::string>> lines;
  int no = 0;
  auto flush = [&]() {
    types_[current] = parseType(current, lines);
    lines.clear();
  };
  while (std::getline(in, line)) {
    ++no;
    const std::string t = trim(line);
    if (t.size() >= 10 && t.find_first_not_of('=') == std::string::npos) {
      flush();
      current.clear();
      continue;
    }
    if (current.empty() && t.rfind("MSG:", 0) == 0) {
      current = trim(t.substr(4));
      continue;
    }
    lines.emplace_back(no, line);
  }
  if (!current.empty()) flush();
  if (!types_.count("std_msgs/Header")) {
    // Old bags omit Header's definition: it is fixed.
    types_["std_msgs/Header"] = parseType("std_msgs/Header", {{1, "uint32 seq"}, {2, "time stamp"}, {3, "string frame_id"}});
  }
}

const MsgType* Schema::find(const std::string& type) const {
  auto it = types_.find(type);
  return it == types_.end() ? nullptr : &it->second;
}

void decode(const Schema& schema, const std::uint8_t* data, std::size_t size, Message& out) {
  out.values_.clear();
  out.raw.assign(data, data + size);
  Reader r{out.raw.data(), out.raw.size()};
  decodeType(schema, schema.mainType(), r, "", out, 0);
}

// ------------------------------------------------------------------ definitions dvio writes
namespace {
const char* kSep = "================================================================================\n";

std::string header() { return std::string(kSep) + "MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n"; }
std::string vector3() { return std::string(kSep) + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"; }
std::string quaternion() {
  return std::string(kSep) + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";
}
std::string point() { return std::string(kSep) + "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"; }
std::string pose() {
  return std::string(kSep) + "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n" + point() + quaternion();
}
std::string twist() { return std::string(kSep) + "MSG: geometry_msgs/Twist\nVector3  linear\nVector3  angular\n" + vector3(); }
}  // namespace

std::string definitionOf(const std::string& type) {
  if (type == "std_msgs/String") return "string data\n";
  if (type == "sensor_msgs/Imu")
    return "Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n"
           "geometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n"
           "geometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n" +
           header() + quaternion() + vector3();
  if (type == "geometry_msgs/TwistWithCovarianceStamped")
    return "Header header\nTwistWithCovariance twist\n" + header() + std::string(kSep) +
           "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n" + twist();
  if (type == "geometry_msgs/TwistStamped") return "Header header\nTwist twist\n" + header() + twist();
  if (type == "sensor_msgs/FluidPressure") return "Header header\nfloat64 fluid_pressure\nfloat64 variance\n" + header();
  if (type == "geometry_msgs/PoseStamped") return "Header header\nPose pose\n" + header() + pose();
  if (type == "sensor_msgs/Image")
    return "Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n" +
           header();
  if (type == "sensor_msgs/CompressedImage") return "Header header\nstring format\nuint8[] data\n" + header();
  if (type == "dvio_msgs/DvlBeamRanges")
    return "# Ranges along the 4 DVL beams (m), NaN where a beam had no return (dvio dvl_beams.csv)\n"
           "Header header\nfloat64[4] range\n" + header();
  if (type == "dvio_msgs/FeatureFrame")
    return "# Simulated feature tracks in normalized image coordinates (dvio features.csv)\n"
           "Header header\nint64[] id\nfloat64[] u\nfloat64[] v\n" + header();
  if (type == "waterlinked_a50_ros_driver/DVL")
    return "Header header\nfloat64 time\ngeometry_msgs/Vector3 velocity\nfloat64 fom\nfloat64 altitude\nDVLBeam[] beams\n"
           "bool velocity_valid\nint64 status\nstring form\n" + header() + vector3() + std::string(kSep) +
           "MSG: waterlinked_a50_ros_driver/DVLBeam\nint64 id\nfloat64 velocity\nfloat64 distance\nfloat64 rssi\n"
           "float64 nsd\nbool valid\n";
  if (type == "nortek_dvl/DVL")
    return "Header header\nfloat32 dt_1\nfloat32 dt_2\ngeometry_msgs/Vector3 speed\nfloat32 figure_of_merit\n"
           "float32[4] vertical_distance\n" + header() + vector3();
  return {};
}

namespace {

/// MD5 (RFC 1321), for the md5sum a bag's connection header carries.
std::string md5Hex(const std::string& msg) {
  static const std::uint32_t K[64] = {
      0xd76aa478, 0xe8c7b756, 0x242070db, 0xc1bdceee, 0xf57c0faf, 0x4787c62a, 0xa8304613, 0xfd469501,
      0x698098d8, 0x8b44f7af, 0xffff5bb1, 0x895cd7be, 0x6b901122, 0xfd987193, 0xa679438e, 0x49b40821,
      0xf61e2562, 0xc040b340, 0x265e5a51, 0xe9b6c7aa, 0xd62f105d, 0x02441453, 0xd8a1e681, 0xe7d3fbc8,
      0x21e1cde6, 0xc33707d6, 0xf4d50d87, 0x455a14ed, 0xa9e3e905, 0xfcefa3f8, 0x676f02d9, 0x8d2a4c8a,
      0xfffa3942, 0x8771f681, 0x6d9d6122, 0xfde5380c, 0xa4beea44, 0x4bdecfa9, 0xf6bb4b60, 0xbebfbc70,
      0x289b7ec6, 0xeaa127fa, 0xd4ef3085, 0x04881d05, 0xd9d4d039, 0xe6db99e5, 0x1fa27cf8, 0xc4ac5665,
      0xf4292244, 0x432aff97, 0xab9423a7, 0xfc93a039, 0x655b59c3, 0x8f0ccc92, 0xffeff47d, 0x85845dd1,
      0x6fa87e4f, 0xfe2ce6e0, 0xa3014314, 0x4e0811a1, 0xf7537e82, 0xbd3af235, 0x2ad7d2bb, 0xeb86d391};
  static const int R[64] = {7, 12, 17, 22, 7, 12, 17, 22, 7, 12, 17, 22, 7, 12, 17, 22, 5, 9,  14, 20, 5, 9,
                            14, 20, 5, 9, 14, 20, 5, 9, 14, 20, 4, 11, 16, 23, 4, 11, 16, 23, 4, 11, 16, 23,
                            4, 11, 16, 23, 6, 10, 15, 21, 6, 10, 15, 21, 6, 10, 15, 21, 6, 10, 15, 21};
  std::uint32_t h[4] = {0x67452301, 0xefcdab89, 0x98badcfe, 0x10325476};
  std::string m = msg;
  const std::uint64_t bits = static_cast<std::uint64_t>(msg.size()) * 8;
  m.push_back(static_cast<char>(0x80));
  while (m.size() % 64 != 56) m.push_back('\0');
  for (int i = 0; i < 8; ++i) m.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
  for (size_t off = 0; off < m.size(); off += 64) {
    std::uint32_t w[16];
    for (int i = 0; i < 16; ++i) {
      w[i] = 0;
      for (int b = 0; b < 4; ++b) w[i] |= static_cast<std::uint32_t>(static_cast<unsigned char>(m[off + 4 * i + b])) << (8 * b);
    }
    std::uint32_t a = h[0], b = h[1], c = h[2], d = h[3];
    for (int i = 0; i < 64; ++i) {
      std::uint32_t f;
      int g;
      if (i < 16) f = (b & c) | (~b & d), g = i;
      else if (i < 32) f = (d & b) | (~d & c), g = (5 * i + 1) % 16;
      else if (i < 48) f = b ^ c ^ d, g = (3 * i + 5) % 16;
      else f = c ^ (b | ~d), g = (7 * i) % 16;
      const std::uint32_t tmp = d;
      d = c;
      c = b;
      const std::uint32_t x = a + f + K[i] + w[g];
      b = b + ((x << R[i]) | (x >> (32 - R[i])));
      a = tmp;
    }
    h[0] += a, h[1] += b, h[2] += c, h[3] += d;
  }
  std::string out;
  for (std::uint32_t v : h)
    for (int b = 0; b < 4; ++b) out += fmt::format("{:02x}", (v >> (8 * b)) & 0xff);
  return out;
}

/// ROS's md5 text of a type: its fields, with each message-typed field's type replaced by that
/// type's md5 (genmsg's compute_md5_text; constants would come first, dvio's types have none).
std::string md5OfType(const Schema& s, const std::string& type) {
  const MsgType* mt = s.find(type);
  if (!mt) return "*";
  std::string text;
  for (const Field& f : mt->fields) {
    if (!text.empty()) text += "\n";
    if (f.builtin) {
      text += f.type;
      if (f.array) text += f.fixed >= 0 ? fmt::format("[{}]", f.fixed) : std::string("[]");
      text += " " + f.name;
    } else {
      text += md5OfType(s, f.type) + " " + f.name;
    }
  }
  return md5Hex(text);
}

}  // namespace

std::string md5Of(const std::string& type) {
  const std::string def = definitionOf(type);
  if (def.empty()) return "*";
  return md5OfType(Schema(type, def), type);
}

std::string md5OfText(const std::string& text) { return md5Hex(text); }

std::string md5OfDefinition(const std::string& type, const std::string& definition) {
  return md5OfType(Schema(type, definition), type);
}

}  // namespace dvio::sources::ros
