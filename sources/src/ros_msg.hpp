// A dynamic decoder of the ROS1 serialization, driven by the message definition text a bag stores
// in each connection header (../shared/spec/NOTES.md): the main type's fields, then each dependency after a line
// of 80 '=' and "MSG: pkg/Type".  Little endian; strings and variable arrays are prefixed by a
// uint32 length, fixed arrays are not; time/duration are two 32-bit words.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace dvio::sources::ros {

struct Field {
  std::string type;  ///< builtin ("float64") or a resolved message type ("geometry_msgs/Vector3")
  std::string name;
  bool array = false;
  long fixed = -1;  ///< fixed array length, -1 for variable
  bool builtin = false;
};

struct MsgType {
  std::string name;
  std::vector<Field> fields;
};

/// The types of one definition: the main type and its dependencies, by full name.
class Schema {
 public:
  /// Parses `definition` of type `type` (pkg/Name).  Throws std::runtime_error naming the line.
  Schema(const std::string& type, const std::string& definition);
  const std::string& mainType() const { return main_; }
  const MsgType* find(const std::string& type) const;

 private:
  std::string main_;
  std::map<std::string, MsgType> types_;
};
using SchemaPtr = std::shared_ptr<const Schema>;

/// One decoded value: a number (exact integers kept in `i`), a time (ns), a string or a byte blob.
struct Value {
  enum Kind { Number, Integer, Time, String, Bytes } kind = Number;
  double num = 0.0;
  std::int64_t i = 0;  ///< Integer, Time (ns), Bytes (offset into the message)
  std::string str;     ///< String
  std::size_t size = 0;  ///< Bytes: length
  double asDouble() const { return kind == Number ? num : static_cast<double>(i); }
};

/// A decoded message: field paths ("header.stamp", "twist.twist.linear.x", "beams[2].distance",
/// "covariance[4]") to values; a variable array's length is at "name[]"; uint8/int8 arrays are one
/// Bytes value (the image data) pointing into `raw`.
class Message {
 public:
  const Value* find(const std::string& path) const {
    auto it = values_.find(path);
    return it == values_.end() ? nullptr : &it->second;
  }
  std::vector<std::uint8_t> raw;
  std::unordered_map<std::string, Value> values_;
};

/// Decodes `data` (one serialized message of the schema's main type).  Throws std::runtime_error
/// ("message ends early", ...) on a message that does not match its definition.
void decode(const Schema& schema, const std::uint8_t* data, std::size_t size, Message& out);

// ---- encoding (for `dvio convert --to bag` and the tests): values by path, the same layout.
class Encoder {
 public:
  void u8(std::uint8_t v) { buf.push_back(v); }
  void boolean(bool v) { u8(v ? 1 : 0); }
  void u32(std::uint32_t v) { raw(&v, 4); }
  void i64(std::int64_t v) { raw(&v, 8); }
  void f32(float v) { raw(&v, 4); }
  void f64(double v) { raw(&v, 8); }
  void time(std::int64_t ns) {
    u32(static_cast<std::uint32_t>(ns / 1000000000));
    u32(static_cast<std::uint32_t>(ns % 1000000000));
  }
  void string(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    raw(s.data(), s.size());
  }
  void bytes(const std::uint8_t* p, std::size_t n) {
    u32(static_cast<std::uint32_t>(n));
    raw(p, n);
  }
  /// std_msgs/Header: seq, stamp, frame_id.
  void header(std::uint32_t seq, std::int64_t stamp_ns, const std::string& frame) {
    u32(seq);
    time(stamp_ns);
    string(frame);
  }
  void raw(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    buf.insert(buf.end(), b, b + n);
  }
  std::vector<std::uint8_t> buf;
};

/// The full definition text of `type` (with its dependencies) for the types dvio writes and
/// the tests use, as a bag stores it; "" for an unknown type.
std::string definitionOf(const std::string& type);
/// MD5 of a definition as ROS computes it (md5 of the "canonical" text with dependency md5s);
/// bags keep it, readers (ours) ignore it, other tools compare it.
std::string md5Of(const std::string& type);
/// The md5sum of `type` from its full definition text.
std::string md5OfDefinition(const std::string& type, const std::string& definition);
/// MD5 of a text as lower-case hex (RFC 1321).
std::string md5OfText(const std::string& text);

}  // namespace dvio::sources::ros
