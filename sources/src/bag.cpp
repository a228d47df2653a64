// ROS1 bags as streaming sources (docs/dataset.md "ROS1 bags", docs/config.md "topics"): the
// container is read and checked by dvio (bag_file.cpp; no ROS master, no catkin; bz2 and lz4
// chunks; a bag without index read chunk by chunk) and messages are decoded from the message
// definitions the bag stores, so a bag from a driver whose package is not installed reads.
#include "bag.hpp"

#include "bag_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <queue>
#include <set>
#include <sstream>

#include "dvio/camera_frame.hpp"
#include "dvio/error.hpp"
#include "dvio/runtime/yaml_section.hpp"
#include "dvio/sources/folder.hpp"

namespace dvio::sources {

namespace fs = std::filesystem;

namespace {

const std::string kMetaTopic = "/dvio/meta";

// ------------------------------------------------------------------ adapters: message -> measurement
struct Binding {
  std::string stream;  ///< imu, camera, dvl, dvl_beams, pressure, features, groundtruth, camera_info
  std::string topic;
  std::string type;            ///< the topic's message type
  bool receive_time = false;   ///< stamp with the bag's receive time instead of header.stamp
  std::map<std::string, std::string> fields;  ///< field mapping for types without an adapter
  std::string where;           ///< config file:line of the binding, for errors
};

/// Stream names of the `topics:` section and the message types each takes without a mapping.
const std::map<std::string, std::vector<std::string>>& adapters() {
  static const std::map<std::string, std::vector<std::string>> m = {
      {kImuStream, {"sensor_msgs/Imu"}},
      {mtype::kCamera, {"sensor_msgs/Image", "sensor_msgs/CompressedImage"}},
      {"camera_info", {"sensor_msgs/CameraInfo"}},
      {mtype::kPressure, {"sensor_msgs/FluidPressure"}},
      {mtype::kDvl,
       {"geometry_msgs/TwistWithCovarianceStamped", "geometry_msgs/TwistStamped", "waterlinked_a50_ros_driver/DVL",
        "nortek_dvl/DVL"}},
      {mtype::kDvlBeams, {"dvio_msgs/DvlBeamRanges", "waterlinked_a50_ros_driver/DVL", "nortek_dvl/DVL"}},
      {mtype::kFeatures, {"dvio_msgs/FeatureFrame"}},
      {"groundtruth",
       {"geometry_msgs/PoseStamped", "geometry_msgs/PoseWithCovarianceStamped", "nav_msgs/Odometry"}},
  };
  return m;
}
/// Fields a mapping (topics.<stream>.fields) must give, for types without an adapter.
const std::map<std::string, std::vector<std::string>>& mappedFields() {
  static const std::map<std::string, std::vector<std::string>> m = {
      {mtype::kDvl, {"vx", "vy", "vz"}},  // + optional "valid"
      {mtype::kDvlBeams, {"r1", "r2", "r3", "r4"}},
      {mtype::kPressure, {"pressure"}},
      {kImuStream, {"wx", "wy", "wz", "ax", "ay", "az"}},
  };
  return m;
}

std::string errWhere(const std::string& bag, const Binding& b) { return fmt::format("{}: topic '{}' ({})", bag, b.topic, b.type); }

struct Decoded {
  const ros::Message& m;
  const std::string& bag;
  const Binding& b;
  double num(const std::string& path) const {
    const ros::Value* v = m.find(path);
    if (!v || v->kind == ros::Value::String || v->kind == ros::Value::Bytes)
      throw InputError(fmt::format("{}: the message has no number field '{}'.", errWhere(bag, b), path));
    return v->asDouble();
  }
  bool has(const std::string& path) const { return m.find(path) != nullptr; }
  std::int64_t count(const std::string& path) const {
    const ros::Value* v = m.find(path + "[]");
    return v ? v->i : 0;
  }
  std::string str(const std::string& path) const {
    const ros::Value* v = m.find(path);
    if (!v || v->kind != ros::Value::String)
      throw InputError(fmt::format("{}: the message has no string field '{}'.", errWhere(bag, b), path));
    return v->str;
  }
  std::pair<const std::uint8_t*, std::size_t> bytes(const std::string& path) const {
    const ros::Value* v = m.find(path);
    if (!v || v->kind != ros::Value::Bytes)
      throw InputError(fmt::format("{}: the message has no byte array '{}'.", errWhere(bag, b), path));
    return {m.raw.data() + v->i, v->size};
  }
  Vec3 vec(const std::string& p) const { return Vec3(num(p + ".x"), num(p + ".y"), num(p + ".z")); }
};

/// The image of a sensor_msgs/Image as 8-bit grey.
cv::Mat imageToGray(const std::vector<std::uint8_t>& data, int w, int h, int step, const std::string& enc,
                    const std::string& where) {
  auto need = [&](int bpp) {
    if (step < w * bpp || static_cast<std::size_t>(step) * static_cast<std::size_t>(h) > data.size())
      throw InputError(fmt::format("{}: the image data ({} bytes) is shorter than {} rows of {} bytes.", where,
                                   data.size(), h, step));
  };
  uchar* p = const_cast<uchar*>(data.data());
  if (enc == "mono8" || enc == "8UC1") {
    need(1);
    return cv::Mat(h, w, CV_8UC1, p, static_cast<size_t>(step)).clone();
  }
  if (enc == "mono16" || enc == "16UC1") {
    need(2);
    cv::Mat m16(h, w, CV_16UC1, p, static_cast<size_t>(step)), out;
    m16.convertTo(out, CV_8U, 1.0 / 256.0);
    return out;
  }
  if (enc == "bgr8" || enc == "rgb8") {
    need(3);
    cv::Mat c(h, w, CV_8UC3, p, static_cast<size_t>(step)), out;
    cv::cvtColor(c, out, enc == "bgr8" ? cv::COLOR_BGR2GRAY : cv::COLOR_RGB2GRAY);
    return out;
  }
  if (enc == "bgra8" || enc == "rgba8") {
    need(4);
    cv::Mat c(h, w, CV_8UC4, p, static_cast<size_t>(step)), out;
    cv::cvtColor(c, out, enc == "bgra8" ? cv::COLOR_BGRA2GRAY : cv::COLOR_RGBA2GRAY);
    return out;
  }
  throw InputError(fmt::format("{}: image encoding '{}' is not one of mono8, mono16, bgr8, rgb8, bgra8.", where, enc));
}

std::string describe(const std::exception& e) {
  std::string w = e.what();
  while (!w.empty() && (w.back() == '.' || w.back() == '\n')) w.pop_back();
  return w;
}

}  // namespace

// ------------------------------------------------------------------ BagSource
struct BagSource::Impl {
  std::string path;
  std::shared_ptr<const bagfile::BagIndex> index;  ///< shared by the readers, each with its own file handle
  std::vector<std::string> warnings;
  std::vector<BagTopic> topics;
  std::map<std::string, Binding> bindings;  ///< by stream
  std::map<std::string, ros::SchemaPtr> schemas;  ///< by topic
  DatasetMeta meta;
  std::int64_t origin = 0;
};

namespace {

/// Decoding reader of one topic: messages in bag order, re-sorted by stamp in a bounded window so
/// that a stream whose header stamps are a little out of receive order still reads in time order.
class TopicReader {
 public:
  TopicReader(std::shared_ptr<const bagfile::BagIndex> index, const Binding& b, ros::SchemaPtr schema,
              std::int64_t origin)
      : path_(index->path), cursor_(index, b.topic), b_(b), schema_(std::move(schema)), origin_(origin),
        file_(std::make_shared<const std::string>(fmt::format("{} {}", path_, b.topic))) {}
  /// Next message (decoded) and its stamp in ns; false at the end.
  bool next(ros::Message& m, std::int64_t& ns) {
    try {
      const std::uint8_t* data = nullptr;
      std::size_t size = 0;
      if (!cursor_.next(data, size, ns)) return false;
      ros::decode(*schema_, data, size, m);
      ++count_;
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {
      throw InputError(fmt::format("{}: message {} cannot be read: {}.", errWhere(path_, b_), count_ + 1, describe(e)));
    }
    if (!b_.receive_time) {
      const ros::Value* st = m.find("header.stamp");
      if (!st)
        throw InputError(fmt::format("{}: the message has no header stamp; set 'stamps: receive' for this topic.",
                                     errWhere(path_, b_)));
      ns = st->i;
    }
    return true;
  }
  double seconds(std::int64_t ns) const { return static_cast<double>(ns - origin_) / 1e9; }
  Origin origin() const { return Origin{file_, 0}; }
  const std::string& path() const { return path_; }
  const Binding& binding() const { return b_; }
  long count() const { return count_; }

 private:
  std::string path_;
  bagfile::TopicCursor cursor_;
  Binding b_;
  ros::SchemaPtr schema_;
  std::int64_t origin_;
  std::shared_ptr<const std::string> file_;
  long count_ = 0;
};

MeasurementPtr toMeasurement(const Decoded& d, double t, const std::string& stream) {
  const std::string& type = d.b.type;
  const auto& f = d.b.fields;
  if (!f.empty()) {
    auto g = [&](const char* k) { return d.num(f.at(k)); };
    if (stream == mtype::kDvl) {
      const bool valid = f.count("valid") ? g("valid") != 0.0 : true;
      return std::make_shared<DvlVelocity>(t, Vec3(g("vx"), g("vy"), g("vz")), valid);
    }
    if (stream == mtype::kDvlBeams) {
      std::array<double, 4> r{g("r1"), g("r2"), g("r3"), g("r4")};
      for (double& x : r)
        if (!(x > 0.0) || !std::isfinite(x)) x = std::numeric_limits<double>::quiet_NaN();
      return std::make_shared<DvlBeamRanges>(t, r);
    }
    if (stream == mtype::kPressure) return std::make_shared<PressureReading>(t, g("pressure"));
  }
  if (stream == mtype::kPressure) return std::make_shared<PressureReading>(t, d.num("fluid_pressure"));
  if (stream == mtype::kDvl) {
    if (type == "geometry_msgs/TwistWithCovarianceStamped") {
      Mat3 cov;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) cov(r, c) = d.num(fmt::format("twist.covariance[{}]", r * 6 + c));
      // A negative first element marks an invalid measurement (the UUV simulator's convention).
      const bool valid = !(cov(0, 0) < 0.0);
      return std::make_shared<DvlVelocity>(t, d.vec("twist.twist.linear"), valid, valid ? cov : Mat3::Zero().eval());
    }
    if (type == "geometry_msgs/TwistStamped") return std::make_shared<DvlVelocity>(t, d.vec("twist.linear"), true);
    if (type == "waterlinked_a50_ros_driver/DVL")
      return std::make_shared<DvlVelocity>(t, d.vec("velocity"), d.num("velocity_valid") != 0.0);
    if (type == "nortek_dvl/DVL") {
      const Vec3 v = d.vec("speed");
      // Nortek bottom track reports -32.768 m/s for a velocity it could not measure.
      const bool valid = v.allFinite() && (v.array() > -32.7).all();
      return std::make_shared<DvlVelocity>(t, v, valid);
    }
  }
  if (stream == mtype::kDvlBeams) {
    std::array<double, 4> r;
    r.fill(std::numeric_limits<double>::quiet_NaN());
    if (type == "dvio_msgs/DvlBeamRanges") {
      for (size_t i = 0; i < 4; ++i) r[i] = d.num(fmt::format("range[{}]", i));
    } else if (type == "waterlinked_a50_ros_driver/DVL") {
      for (std::int64_t i = 0; i < d.count("beams"); ++i) {
        const std::string p = fmt::format("beams[{}]", i);
        const double id = d.num(p + ".id"), dist = d.num(p + ".distance");
        if (id >= 0 && id <= 3 && d.num(p + ".valid") != 0.0 && dist > 0.0) r[static_cast<size_t>(id)] = dist;
      }
    } else if (type == "nortek_dvl/DVL") {
      for (size_t i = 0; i < 4; ++i) {
        const double x = d.num(fmt::format("vertical_distance[{}]", i));
        if (x > 0.0 && std::isfinite(x)) r[i] = x;
      }
    }
    return std::make_shared<DvlBeamRanges>(t, r);
  }
  if (stream == mtype::kFeatures) {
    std::vector<FeatureObservation> obs(static_cast<size_t>(d.count("id")));
    if (d.count("u") != d.count("id") || d.count("v") != d.count("id"))
      throw InputError(fmt::format("{}: the id, u and v lists differ in length.", errWhere(d.bag, d.b)));
    for (size_t i = 0; i < obs.size(); ++i)
      obs[i] = {static_cast<long>(d.num(fmt::format("id[{}]", i))), d.num(fmt::format("u[{}]", i)),
                d.num(fmt::format("v[{}]", i))};
    return std::make_shared<FeatureFrame>(t, std::move(obs));
  }
  if (stream == mtype::kCamera) {
    const auto [p, n] = d.bytes("data");
    auto data = std::make_shared<std::vector<std::uint8_t>>(p, p + n);
    const std::string where = errWhere(d.bag, d.b);
    if (type == "sensor_msgs/CompressedImage") {
      const std::string format = d.str("format");
      return std::make_shared<CameraFrame>(t, std::string(), [data, where]() {
        cv::Mat m = cv::imdecode(*data, cv::IMREAD_GRAYSCALE);
        return m;  // empty when it does not decode: the visual plugin logs and skips the frame
      });
    }
    const int w = static_cast<int>(d.num("width")), h = static_cast<int>(d.num("height"));
    const int step = static_cast<int>(d.num("step"));
    const std::string enc = d.str("encoding");
    // Checked now, decoded when the plugin asks (CameraFrame::image).
    static const std::set<std::string> encodings = {"mono8", "8UC1", "mono16", "16UC1", "bgr8", "rgb8", "bgra8", "rgba8"};
    if (!encodings.count(enc))
      throw InputError(fmt::format("{}: image encoding '{}' is not one of mono8, mono16, bgr8, rgb8, bgra8.", where, enc));
    return std::make_shared<CameraFrame>(t, std::string(),
                                         [data, w, h, step, enc, where]() { return imageToGray(*data, w, h, step, enc, where); });
  }
  throw InputError(fmt::format("{}: no adapter turns a {} into a '{}' measurement.", errWhere(d.bag, d.b), type, stream));
}

/// A measurement stream of the bag, in stamp order within a bounded reorder window.
class BagStreamReader final : public StreamReader {
 public:
  BagStreamReader(std::unique_ptr<TopicReader> r, std::string stream) : r_(std::move(r)), stream_(std::move(stream)) {}
  MeasurementPtr next() override {
    while (heap_.size() < kWindow && !done_) {
      std::int64_t ns = 0;
      if (!r_->next(msg_, ns)) {
        done_ = true;
        break;
      }
      const Decoded d{msg_, r_->path(), r_->binding()};
      heap_.push({ns, seq_++, toMeasurement(d, r_->seconds(ns), stream_)});
    }
    if (heap_.empty()) return nullptr;
    MeasurementPtr m = heap_.top().m;
    heap_.pop();
    return m;
  }
  Origin origin() const override { return r_->origin(); }

 private:
  static constexpr size_t kWindow = 16;
  struct Item {
    std::int64_t ns;
    long seq;
    MeasurementPtr m;
    bool operator<(const Item& o) const { return ns != o.ns ? ns > o.ns : seq > o.seq; }  // min-heap
  };
  std::unique_ptr<TopicReader> r_;
  std::string stream_;
  ros::Message msg_;
  std::priority_queue<Item> heap_;
  long seq_ = 0;
  bool done_ = false;
};

class BagImuReader final : public ImuReader {
 public:
  explicit BagImuReader(std::unique_ptr<TopicReader> r) : r_(std::move(r)) {}
  bool next(ImuSample& s) override {
    while (true) {
      std::int64_t ns = 0;
      if (!r_->next(msg_, ns)) return false;
      const Decoded d{msg_, r_->path(), r_->binding()};
      const auto& f = r_->binding().fields;
      if (!f.empty()) {
        s.w = Vec3(d.num(f.at("wx")), d.num(f.at("wy")), d.num(f.at("wz")));
        s.a = Vec3(d.num(f.at("ax")), d.num(f.at("ay")), d.num(f.at("az")));
      } else {
        s.w = d.vec("angular_velocity");
        s.a = d.vec("linear_acceleration");
      }
      s.t = r_->seconds(ns);
      // The propagator needs increasing stamps: a repeated or older IMU stamp is dropped.
      if (have_ && ns <= last_ns_) continue;
      have_ = true;
      last_ns_ = ns;
      return true;
    }
  }
  Origin origin() const override { return r_->origin(); }

 private:
  std::unique_ptr<TopicReader> r_;
  ros::Message msg_;
  std::int64_t last_ns_ = 0;
  bool have_ = false;
};

/// The bag's topics: type and definition of each topic's first connection, counts and receive
/// spans of the messages the index holds.
std::vector<BagTopic> listTopics(const bagfile::BagIndex& idx) {
  std::vector<BagTopic> out;
  for (const auto& [topic, entries] : idx.by_topic) {
    BagTopic t;
    t.topic = topic;
    for (const bagfile::Connection& c : idx.connections)
      if (c.topic == topic) {
        t.type = c.type;
        t.definition = c.definition;
        break;
      }
    t.count = entries.size();
    if (!entries.empty()) {
      t.first_receive_ns = entries.front().ns;
      t.last_receive_ns = entries.back().ns;
    }
    out.push_back(t);
  }
  return out;
}

/// What the container reader left out, one line per kind: a bag read without its index (the span
/// read and the bytes lost), messages with an invalid receive time (the count, per topic).
std::vector<std::string> containerWarnings(const bagfile::BagIndex& idx, std::int64_t origin) {
  std::vector<std::string> out;
  if (!idx.indexed) {
    std::int64_t first = -1, last = -1;
    for (const auto& [topic, e] : idx.by_topic)
      if (!e.empty()) {
        first = first < 0 ? e.front().ns : std::min(first, e.front().ns);
        last = std::max(last, e.back().ns);
      }
    const bagfile::Recovery& r = idx.recovery;
    const std::uint64_t lost = r.file_bytes - r.read_bytes;
    const std::string span =
        first < 0 ? std::string("no messages")
                  : fmt::format("t = {:.3f} .. {:.3f} s", static_cast<double>(first - origin) / 1e9,
                                static_cast<double>(last - origin) / 1e9);
    out.push_back(fmt::format("{}: the bag has no index ({}): read chunk by chunk up to its last complete chunk, {} "
                              "chunk{}, {}; {} of {} bytes ({:.1f} %) after byte {} are lost",
                              idx.path, r.why, r.chunks, r.chunks == 1 ? "" : "s", span, lost, r.file_bytes,
                              r.file_bytes ? 100.0 * static_cast<double>(lost) / static_cast<double>(r.file_bytes) : 0.0,
                              r.read_bytes));
  }
  long n = 0;
  std::vector<std::string> per;
  for (const auto& [topic, k] : idx.invalid_time) {
    n += k;
    per.push_back(fmt::format("{} on {}", k, topic));
  }
  if (n > 0)
    out.push_back(fmt::format("{}: {} message{} with a receive time of 0 (not a valid ROS time) left out: {}", idx.path,
                              n, n == 1 ? "" : "s", fmt::join(per, ", ")));
  return out;
}

std::string scalar(const ConfigNode& n, const std::string& key) {
  if (n.kind != ConfigNode::Kind::Scalar)
    throw InputError(fmt::format("{}: key 'topics.{}' should be a topic name.", n.where(), key));
  return n.scalar;
}

const BagTopic* findTopic(const std::vector<BagTopic>& topics, const std::string& topic) {
  for (const auto& t : topics)
    if (t.topic == topic) return &t;
  return nullptr;
}

ros::SchemaPtr parseSchema(const std::string& path, const BagTopic& t) {
  try {
    return std::make_shared<ros::Schema>(t.type, t.definition);
  } catch (const std::exception& e) {
    // fuzz_bag's finding (fuzz/regressions/bag/): a broken definition escaped as a std::runtime_error.
    throw InputError(fmt::format("{}: topic '{}' has a message definition that cannot be parsed: {}.", path, t.topic,
                                 describe(e)));
  }
}

/// The meta on /dvio/meta (bags written by dvio convert); false when the bag has none.
bool readOwnMeta(const std::shared_ptr<const bagfile::BagIndex>& index, const std::vector<BagTopic>& topics,
                 DatasetMeta& meta) {
  const BagTopic* t = findTopic(topics, kMetaTopic);
  if (!t) return false;
  const std::string& path = index->path;
  Binding b{"meta", kMetaTopic, t->type, true, {}, ""};
  if (b.type != "std_msgs/String")
    throw InputError(fmt::format("{}: topic '{}' should be a std_msgs/String holding meta.yaml but is a {}.", path,
                                 kMetaTopic, b.type));
  TopicReader r(index, b, parseSchema(path, *t), 0);
  ros::Message m;
  std::int64_t ns = 0;
  if (!r.next(m, ns)) return false;
  const ros::Value* v = m.find("data");
  meta = parseMeta(v ? v->str : std::string(), fmt::format("{} topic {}", path, kMetaTopic));
  return true;
}

/// `stamps: header | receive` (of the section or of one stream).
bool receiveStamps(const ConfigNode& s, const std::string& key) {
  const std::string v = scalar(s, key);
  if (v != "header" && v != "receive")
    throw InputError(fmt::format("{}: key 'topics.{}' should be 'header' or 'receive' but is '{}'.", s.where(), key, v));
  return v == "receive";
}

/// The `topics:` section (docs/config.md), read by the strict YAML reader: its keys are the
/// streams the adapters feed, `meta` and `stamps`.  A key written `~` is judged, not dropped (it
/// is no topic name): YamlSection::entry.
struct TopicsSection {
  const ConfigNode* meta = nullptr;  ///< topics.meta: a meta.yaml file
  bool receive_default = false;      ///< topics.stamps
  std::map<std::string, const ConfigNode*> streams;  ///< topics.<stream> as written
  bool camera_info = false;          ///< topics.camera_info given
};

TopicsSection readTopicsSection(const ConfigNode* topics) {
  TopicsSection out;
  if (!topics || topics->isNull()) return out;
  if (!topics->isMap())
    throw InputError(fmt::format("{}: key 'topics' should be a map of stream: topic.", topics->where()));
  YamlSection s(topics, "topics", topics->file);
  // Every key is known before any is read: an unknown one is the first error.
  out.meta = s.entry("meta");
  const ConfigNode* stamps = s.entry("stamps");
  for (const auto& [stream, types] : adapters())
    if (const ConfigNode* n = s.entry(stream)) out.streams[stream] = n;
  s.finish();
  if (stamps) out.receive_default = receiveStamps(*stamps, "stamps");
  out.camera_info = out.streams.count("camera_info") > 0;
  return out;
}

/// topics.<stream>.fields: the message fields of a type without an adapter.
void readFieldMapping(const ConfigNode& fm, const std::string& stream, Binding& b) {
  const auto need = mappedFields().find(stream);
  if (need == mappedFields().end())
    throw InputError(fmt::format("{}: stream '{}' takes no field mapping (only dvl, dvl_beams, pressure, imu do).",
                                 fm.where(), stream));
  YamlSection f(&fm, "topics." + stream + ".fields", fm.file);
  std::vector<std::string> allowed = need->second;
  if (stream == mtype::kDvl) allowed.push_back("valid");
  for (const auto& k : allowed)
    if (const ConfigNode* v = f.entry(k)) b.fields[k] = scalar(*v, stream + ".fields." + k);
  f.finish();
  for (const auto& k : need->second)
    if (!b.fields.count(k)) f.missing(k);
}

/// The binding a config gives a stream: a topic name, or a map of topic, stamps and fields.
Binding configuredBinding(const std::string& stream, const ConfigNode& n, bool receive_default) {
  Binding b;
  b.stream = stream;
  b.receive_time = receive_default;
  b.where = n.where();
  if (n.kind == ConfigNode::Kind::Scalar) {
    b.topic = n.scalar;
    return b;
  }
  if (!n.isMap())
    throw InputError(fmt::format("{}: key 'topics.{}' should be a topic name or a map.", n.where(), stream));
  YamlSection s(&n, "topics." + stream, n.file);
  const ConfigNode *t = s.entry("topic"), *st = s.entry("stamps"), *fm = s.entry("fields");
  s.finish();
  if (!t) s.missing("topic");
  b.topic = scalar(*t, stream + ".topic");
  if (st) b.receive_time = receiveStamps(*st, stream + ".stamps");
  if (fm) readFieldMapping(*fm, stream, b);
  return b;
}

/// A configured binding's topic must be in the bag, of a type the stream takes (or mapped).
void checkConfiguredBinding(Binding& b, const std::vector<std::string>& types, const std::vector<BagTopic>& topics,
                            const std::string& path) {
  const BagTopic* t = findTopic(topics, b.topic);
  if (!t)
    throw InputError(fmt::format("{}: the bag has no topic '{}' (topics.{} at {}); 'dvio info {}' lists its topics.",
                                 path, b.topic, b.stream, b.where, path));
  b.type = t->type;
  if (b.fields.empty() && std::find(types.begin(), types.end(), b.type) == types.end())
    throw InputError(fmt::format("{}: topic '{}' is a {}, which has no adapter to stream '{}' (it takes {}); map "
                                 "its fields under topics.{}.fields.",
                                 path, b.topic, b.type, b.stream, fmt::join(types, ", "), b.stream));
}

/// Without a config entry: the one topic of a type the stream takes (none, or ambiguous: unbound).
std::optional<Binding> defaultBinding(const std::string& stream, const std::vector<std::string>& types,
                                      const std::vector<BagTopic>& topics, bool receive_default) {
  std::vector<const BagTopic*> cands;
  for (const auto& t : topics)
    if (std::find(types.begin(), types.end(), t.type) != types.end()) cands.push_back(&t);
  if (cands.size() != 1) return std::nullopt;
  Binding b;
  b.stream = stream;
  b.receive_time = receive_default;
  b.topic = cands[0]->topic;
  b.type = cands[0]->type;
  return b;
}

/// The time origin when the meta has none: the whole second at or before the bag's start.
std::int64_t bagStartSecond(const std::vector<BagTopic>& topics) {
  std::int64_t begin = -1;
  for (const auto& t : topics)
    if (t.count > 0 && (begin < 0 || t.first_receive_ns < begin)) begin = t.first_receive_ns;
  return begin > 0 ? begin / 1000000000 * 1000000000 : 0;
}

/// Intrinsics from the first sensor_msgs/CameraInfo (K row major, D plumb_bob).
void readCameraInfo(TopicReader& r, const std::string& path, CameraModel& c) {
  ros::Message m;
  std::int64_t ns = 0;
  if (!r.next(m, ns)) return;
  const Decoded d{m, path, r.binding()};
  c.width = static_cast<int>(d.num("width"));
  c.height = static_cast<int>(d.num("height"));
  c.fx = d.num("K[0]");
  c.fy = d.num("K[4]");
  c.cx = d.num("K[2]");
  c.cy = d.num("K[5]");
  const std::string model = d.str("distortion_model");
  if (model != "plumb_bob" && model != "rational_polynomial" && d.count("D") > 0)
    throw InputError(fmt::format("{}: camera_info distortion_model '{}' is not supported (plumb_bob is).",
                                 errWhere(path, r.binding()), model));
  for (size_t i = 0; i < 4; ++i) c.dist[i] = static_cast<std::int64_t>(i) < d.count("D") ? d.num(fmt::format("D[{}]", i)) : 0.0;
}

}  // namespace

BagSource::BagSource(const std::string& path, const SourceOptions& opt) : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.path = path;
  I.index = bagfile::readIndex(path);
  I.topics = listTopics(*I.index);
  // ---- meta: the bag's own (written by dvio convert), else topics.meta
  bool have_meta = readOwnMeta(I.index, I.topics, I.meta);
  const TopicsSection topics = readTopicsSection(opt.topics);
  if (topics.meta) {
    fs::path p = scalar(*topics.meta, "meta");
    if (p.is_relative()) p = fs::path(topics.meta->file).parent_path() / p;
    I.meta = readMeta(p.string());
    have_meta = true;
  }
  if (!have_meta && opt.need_meta)
    throw InputError(fmt::format("{}: the bag holds no {} and the config names no 'topics.meta' file (a meta.yaml "
                                 "with the rig's extrinsics and noise figures, docs/dataset.md).",
                                 path, kMetaTopic));
  // ---- bindings: the config's, else every stream whose adapter type appears on exactly one topic
  for (const auto& [stream, types] : adapters()) {
    std::optional<Binding> b;
    if (const auto it = topics.streams.find(stream); it != topics.streams.end()) {
      b = configuredBinding(stream, *it->second, topics.receive_default);
      checkConfiguredBinding(*b, types, I.topics, path);
    } else {
      b = defaultBinding(stream, types, I.topics, topics.receive_default);
    }
    if (!b) continue;
    I.bindings[stream] = *b;
    if (!I.schemas.count(b->topic)) I.schemas[b->topic] = parseSchema(path, *findTopic(I.topics, b->topic));
  }
  if (!I.bindings.count(kImuStream) && opt.need_meta)
    throw InputError(fmt::format("{}: no IMU topic: the bag has {} sensor_msgs/Imu topics; name one as 'topics.imu'.",
                                 path, std::count_if(I.topics.begin(), I.topics.end(),
                                                     [](const BagTopic& t) { return t.type == "sensor_msgs/Imu"; })));
  // ---- the time origin: meta's (our bags), else the whole second at or before the bag's start
  I.origin = I.meta.time_origin_ns != 0 ? I.meta.time_origin_ns : bagStartSecond(I.topics);
  I.meta.time_origin_ns = I.origin;
  I.warnings = containerWarnings(*I.index, I.origin);
  if (I.bindings.count("camera_info") && topics.camera_info) {
    TopicReader r(I.index, I.bindings["camera_info"], I.schemas[I.bindings["camera_info"].topic], I.origin);
    readCameraInfo(r, path, I.meta.camera);
  }
  I.meta.name = I.meta.name.empty() ? fs::path(path).stem().string() : I.meta.name;
}

BagSource::~BagSource() = default;

const std::string& BagSource::uri() const { return impl_->path; }
const DatasetMeta& BagSource::meta() const { return impl_->meta; }
std::string BagSource::directory() const { return fs::path(impl_->path).parent_path().string(); }
const std::vector<BagTopic>& BagSource::topics() const { return impl_->topics; }
std::vector<std::string> BagSource::warnings() const { return impl_->warnings; }
std::map<std::string, std::string> BagSource::bindings() const {
  std::map<std::string, std::string> out;
  for (const auto& [s, b] : impl_->bindings) out[s] = b.topic;
  return out;
}

std::vector<StreamInfo> BagSource::streams() const {
  std::vector<StreamInfo> out;
  auto add = [&](const std::string& stream) {
    auto it = impl_->bindings.find(stream);
    if (it == impl_->bindings.end()) return;
    StreamInfo s;
    s.type = stream;
    s.where = it->second.topic;
    s.format = it->second.type;
    for (const auto& t : impl_->topics)
      if (t.topic == it->second.topic && t.count > 0) {
        s.count = static_cast<long>(t.count);
        // Receive times: the header stamps are known only by reading (dvio info does).
        s.first = static_cast<double>(t.first_receive_ns - impl_->origin) / 1e9;
        s.last = static_cast<double>(t.last_receive_ns - impl_->origin) / 1e9;
      }
    out.push_back(s);
  };
  add(kImuStream);
  for (const auto& [stream, b] : impl_->bindings)
    if (stream != kImuStream && stream != "groundtruth" && stream != "camera_info") add(stream);
  return out;
}

ImuReaderPtr BagSource::openImu() const {
  auto it = impl_->bindings.find(kImuStream);
  if (it == impl_->bindings.end()) throw InputError(impl_->path + ": the bag has no IMU topic (topics.imu).");
  return std::make_unique<BagImuReader>(
      std::make_unique<TopicReader>(impl_->index, it->second, impl_->schemas.at(it->second.topic), impl_->origin));
}

StreamReaderPtr BagSource::openStream(const std::string& type) const {
  auto it = impl_->bindings.find(type);
  if (it == impl_->bindings.end() || type == kImuStream || type == "groundtruth" || type == "camera_info") return nullptr;
  return std::make_unique<BagStreamReader>(
      std::make_unique<TopicReader>(impl_->index, it->second, impl_->schemas.at(it->second.topic), impl_->origin), type);
}

std::vector<StampedPose> BagSource::groundtruth() const {
  std::vector<StampedPose> out;
  auto it = impl_->bindings.find("groundtruth");
  if (it == impl_->bindings.end()) return out;
  TopicReader r(impl_->index, it->second, impl_->schemas.at(it->second.topic), impl_->origin);
  ros::Message m;
  std::int64_t ns = 0;
  const std::string base = it->second.type == "geometry_msgs/PoseStamped" ? "pose" : "pose.pose";
  while (r.next(m, ns)) {
    const Decoded d{m, impl_->path, it->second};
    StampedPose p;
    p.t = r.seconds(ns);
    p.p = d.vec(base + ".position");
    p.q = Quat(d.num(base + ".orientation.w"), d.num(base + ".orientation.x"), d.num(base + ".orientation.y"),
               d.num(base + ".orientation.z"))
              .normalized();
    if (!out.empty() && p.t <= out.back().t) continue;  // TUM needs increasing stamps
    out.push_back(p);
  }
  return out;
}

}  // namespace dvio::sources
