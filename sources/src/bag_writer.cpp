// `dvio convert --to bag`: any source as a ROS1 bag (rosbag_storage, lz4/bz2 chunks), every message
// serialized here from its definition (ros_msg.cpp), so no ROS message package is needed.
#include <fmt/format.h>

#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <ros/serialization.h>
#include <rosbag/bag.h>

#include "bag.hpp"
#include "dvio/camera_frame.hpp"
#include "dvio/error.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sources/sources.hpp"

namespace dvio::sources {

/// A serialized message with its type, md5 and definition given at run time.
struct RawMessage {
  std::string type, md5, definition;
  std::vector<std::uint8_t> data;
};

}  // namespace dvio::sources

namespace ros {
namespace message_traits {
template <>
struct IsMessage<dvio::sources::RawMessage> : TrueType {};
template <>
struct MD5Sum<dvio::sources::RawMessage> {
  static const char* value(const dvio::sources::RawMessage& m) { return m.md5.c_str(); }
  static const char* value() { return "*"; }
};
template <>
struct DataType<dvio::sources::RawMessage> {
  static const char* value(const dvio::sources::RawMessage& m) { return m.type.c_str(); }
  static const char* value() { return "*"; }
};
template <>
struct Definition<dvio::sources::RawMessage> {
  static const char* value(const dvio::sources::RawMessage& m) { return m.definition.c_str(); }
  static const char* value() { return ""; }
};
}  // namespace message_traits
namespace serialization {
template <>
struct Serializer<dvio::sources::RawMessage> {
  template <typename Stream>
  inline static void write(Stream& s, const dvio::sources::RawMessage& m) {
    if (!m.data.empty()) std::memcpy(s.advance(static_cast<uint32_t>(m.data.size())), m.data.data(), m.data.size());
  }
  inline static uint32_t serializedLength(const dvio::sources::RawMessage& m) {
    return static_cast<uint32_t>(m.data.size());
  }
};
}  // namespace serialization
}  // namespace ros

namespace dvio::sources {

namespace {

/// Writes messages of one topic with a fixed type.
class TopicWriter {
 public:
  TopicWriter(rosbag::Bag& bag, std::string topic, const std::string& type) : bag_(bag), topic_(std::move(topic)) {
    msg_.type = type;
    msg_.md5 = ros::md5Of(type);
    msg_.definition = ros::definitionOf(type);
    if (msg_.definition.empty()) throw Error("no definition for message type " + type);
  }
  ros::Encoder& begin() {
    enc_.buf.clear();
    return enc_;
  }
  void write(std::int64_t ns) {
    msg_.data.swap(enc_.buf);
    bag_.write(topic_, ::ros::Time().fromNSec(static_cast<uint64_t>(ns)), msg_);
    msg_.data.swap(enc_.buf);
    ++seq_;
  }
  std::uint32_t seq() const { return seq_; }

 private:
  rosbag::Bag& bag_;
  std::string topic_;
  RawMessage msg_;
  ros::Encoder enc_;
  std::uint32_t seq_ = 0;
};

std::int64_t toNs(double t, std::int64_t origin) { return origin + static_cast<std::int64_t>(std::llround(t * 1e9)); }

template <class T>
const T& as(const Measurement& m, const std::string& stream) {
  const T* p = dynamic_cast<const T*>(&m);
  if (!p) throw Error(fmt::format("a measurement of stream '{}' has the wrong type", stream));
  return *p;
}

}  // namespace

struct BagWriter::Impl {
  std::string path;
  rosbag::Bag bag;
  RawMessage msg;
};

BagWriter::BagWriter(const std::string& path, const std::string& compression) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  try {
    impl_->bag.open(path, rosbag::bagmode::Write);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: cannot write the bag ({}).", path, e.what()));
  }
  if (compression == "lz4") impl_->bag.setCompression(rosbag::compression::LZ4);
  else if (compression == "bz2") impl_->bag.setCompression(rosbag::compression::BZ2);
  else if (compression == "none") impl_->bag.setCompression(rosbag::compression::Uncompressed);
  else throw UsageError(fmt::format("compression '{}' is not one of none, lz4, bz2.", compression));
}
BagWriter::~BagWriter() = default;

void BagWriter::write(const std::string& topic, const std::string& type, const std::string& definition,
                      std::int64_t receive_ns, const std::vector<std::uint8_t>& data) {
  RawMessage& m = impl_->msg;
  m.type = type;
  m.definition = definition;
  m.md5 = ros::md5Of(type);
  if (m.md5 == "*") m.md5 = ros::md5OfDefinition(type, definition);
  m.data = data;
  try {
    impl_->bag.write(topic, ::ros::Time().fromNSec(static_cast<uint64_t>(receive_ns)), m);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: writing topic '{}' failed ({}).", impl_->path, topic, e.what()));
  }
}

void BagWriter::close() { impl_->bag.close(); }

namespace {

/// One measurement as its standard message (docs/dataset.md §3c), header stamp = receive time.
void encodeMeasurement(const std::string& st, const Measurement& m, TopicWriter& w, std::int64_t ns,
                       const StreamReader& r) {
  ros::Encoder& e = w.begin();
  if (st == mtype::kDvl) {
    const auto& d = as<DvlVelocity>(m, st);
    e.header(w.seq(), ns, "dvl");
    e.f64(d.v.x()), e.f64(d.v.y()), e.f64(d.v.z());
    e.f64(0.0), e.f64(0.0), e.f64(0.0);
    // Invalid: covariance[0] = -1; no covariance: all zero.
    for (int i = 0; i < 36; ++i) {
      const int rr = i / 6, cc = i % 6;
      double x = (rr < 3 && cc < 3) ? d.cov(rr, cc) : 0.0;
      if (!d.valid && i == 0) x = -1.0;
      e.f64(x);
    }
  } else if (st == mtype::kDvlBeams) {
    const auto& d = as<DvlBeamRanges>(m, st);
    e.header(w.seq(), ns, "dvl");
    for (double x : d.range) e.f64(x);
  } else if (st == mtype::kPressure) {
    const auto& d = as<PressureReading>(m, st);
    e.header(w.seq(), ns, "pressure");
    e.f64(d.pascal);
    e.f64(0.0);
  } else if (st == mtype::kFeatures) {
    const auto& d = as<FeatureFrame>(m, st);
    e.header(w.seq(), ns, "camera");
    e.u32(static_cast<std::uint32_t>(d.observations.size()));
    for (const auto& o : d.observations) e.i64(o.id);
    e.u32(static_cast<std::uint32_t>(d.observations.size()));
    for (const auto& o : d.observations) e.f64(o.u);
    e.u32(static_cast<std::uint32_t>(d.observations.size()));
    for (const auto& o : d.observations) e.f64(o.v);
  } else {
    const auto& d = as<CameraFrame>(m, st);
    const cv::Mat img = d.image();
    if (img.empty() || img.type() != CV_8UC1)
      throw InputError(fmt::format("{}: the camera frame at t = {:.6f} s has no 8-bit grey image to write.",
                                   r.origin().str(), m.t));
    e.header(w.seq(), ns, "camera");
    e.u32(static_cast<std::uint32_t>(img.rows));
    e.u32(static_cast<std::uint32_t>(img.cols));
    e.string("mono8");
    e.u8(0);
    e.u32(static_cast<std::uint32_t>(img.cols));
    e.u32(static_cast<std::uint32_t>(img.rows * img.cols));
    for (int y = 0; y < img.rows; ++y) e.raw(img.ptr(y), static_cast<size_t>(img.cols));
  }
  w.write(ns);
}

/// One topic being written: `next` loads its stream's next message and gives its receive time
/// (false at the end), `write` writes the loaded one.
struct Feed {
  std::int64_t ns = 0;
  std::function<bool(std::int64_t&)> next;
  std::function<void()> write;
};

/// The feeds of every stream the bag takes: the IMU, the standard streams, the ground truth.
std::vector<Feed> feedsOf(const Source& src, rosbag::Bag& bag, std::int64_t origin) {
  std::vector<Feed> feeds;
  {
    auto w = std::make_shared<TopicWriter>(bag, "/imu", "sensor_msgs/Imu");
    std::shared_ptr<ImuReader> r = src.openImu();
    auto s = std::make_shared<ImuSample>();
    Feed f;
    f.next = [r, s, origin](std::int64_t& ns) {
      if (!r->next(*s)) return false;
      ns = toNs(s->t, origin);
      return true;
    };
    f.write = [w, s, origin]() {
      const std::int64_t ns = toNs(s->t, origin);
      ros::Encoder& e = w->begin();
      e.header(w->seq(), ns, "imu");
      e.f64(0.0), e.f64(0.0), e.f64(0.0), e.f64(1.0);  // orientation unknown:
      e.f64(-1.0);                                     // covariance[0] = -1 (sensor_msgs convention)
      for (int i = 1; i < 9; ++i) e.f64(0.0);
      e.f64(s->w.x()), e.f64(s->w.y()), e.f64(s->w.z());
      for (int i = 0; i < 9; ++i) e.f64(0.0);
      e.f64(s->a.x()), e.f64(s->a.y()), e.f64(s->a.z());
      for (int i = 0; i < 9; ++i) e.f64(0.0);
      w->write(ns);
    };
    feeds.push_back(f);
  }
  static const std::map<std::string, std::pair<const char*, const char*>> topics = {
      {mtype::kDvl, {"/dvl/twist", "geometry_msgs/TwistWithCovarianceStamped"}},
      {mtype::kDvlBeams, {"/dvl/beams", "dvio_msgs/DvlBeamRanges"}},
      {mtype::kPressure, {"/pressure", "sensor_msgs/FluidPressure"}},
      {mtype::kCamera, {"/camera/image", "sensor_msgs/Image"}},
      {mtype::kFeatures, {"/features", "dvio_msgs/FeatureFrame"}}};
  for (const StreamInfo& info : src.streams()) {
    auto t = topics.find(info.type);
    if (t == topics.end()) continue;  // the IMU; plugin-defined streams have no standard message
    std::shared_ptr<StreamReader> r = src.openStream(info.type);
    if (!r) continue;
    auto w = std::make_shared<TopicWriter>(bag, t->second.first, t->second.second);
    auto m = std::make_shared<MeasurementPtr>();
    const std::string st = info.type;
    Feed f;
    f.next = [r, m, origin](std::int64_t& ns) {
      *m = r->next();
      if (!*m) return false;
      ns = toNs((*m)->t, origin);
      return true;
    };
    f.write = [r, m, w, st, origin]() { encodeMeasurement(st, **m, *w, toNs((*m)->t, origin), *r); };
    feeds.push_back(f);
  }
  auto gt = std::make_shared<std::function<bool(StampedPose&)>>(src.groundtruthStream());
  auto p = std::make_shared<StampedPose>();
  auto w = std::make_shared<std::unique_ptr<TopicWriter>>();  // made at the first pose: no topic without one
  Feed f;
  f.next = [gt, p, origin](std::int64_t& ns) {
    if (!(*gt)(*p)) return false;
    ns = toNs(p->t, origin);
    return true;
  };
  f.write = [&bag, w, p, origin]() {
    if (!*w) *w = std::make_unique<TopicWriter>(bag, "/groundtruth", "geometry_msgs/PoseStamped");
    const std::int64_t ns = toNs(p->t, origin);
    ros::Encoder& e = (*w)->begin();
    e.header((*w)->seq(), ns, "world");
    e.f64(p->p.x()), e.f64(p->p.y()), e.f64(p->p.z());
    e.f64(p->q.x()), e.f64(p->q.y()), e.f64(p->q.z()), e.f64(p->q.w());
    (*w)->write(ns);
  };
  feeds.push_back(f);
  return feeds;
}

}  // namespace

void writeBag(const Source& src, const std::string& path, const BagWriteOptions& opt) {
  DatasetMeta meta = src.meta();
  // ROS time 0 is "no time": simulated data (t from 0) is placed at a fixed epoch, which the meta
  // on /dvio/meta records, so that reading the bag back gives the same t.
  if (meta.time_origin_ns == 0) meta.time_origin_ns = 1700000000LL * 1000000000LL;
  const std::int64_t origin = meta.time_origin_ns;
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Write);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: cannot write the bag ({}).", path, e.what()));
  }
  if (opt.compression == "lz4")
    bag.setCompression(rosbag::compression::LZ4);
  else if (opt.compression == "bz2")
    bag.setCompression(rosbag::compression::BZ2);
  else if (opt.compression == "none")
    bag.setCompression(rosbag::compression::Uncompressed);
  else
    throw UsageError(fmt::format("--compression '{}' is not one of none, lz4, bz2.", opt.compression));
  bag.setChunkThreshold(opt.chunk_bytes);
  try {
    // The meta first, stamped at the start.
    {
      ImuReaderPtr r = src.openImu();
      ImuSample s0;
      const double t0 = r->next(s0) ? s0.t : 0.0;
      TopicWriter w(bag, "/dvio/meta", "std_msgs/String");
      w.begin().string(metaYaml(meta));
      w.write(toNs(t0, origin));
    }
    // Then every stream merged in time, as a recorder writes them: each chunk holds a stretch of
    // time of every topic, so a bag cut short loses its end, not some topics.  Equal times go in
    // the order of the feeds (the IMU first).
    std::vector<Feed> feeds = feedsOf(src, bag, origin);
    std::vector<bool> live(feeds.size());
    for (size_t i = 0; i < feeds.size(); ++i) live[i] = feeds[i].next(feeds[i].ns);
    while (true) {
      size_t k = feeds.size();
      for (size_t i = 0; i < feeds.size(); ++i)
        if (live[i] && (k == feeds.size() || feeds[i].ns < feeds[k].ns)) k = i;
      if (k == feeds.size()) break;
      feeds[k].write();
      live[k] = feeds[k].next(feeds[k].ns);
    }
    feeds.clear();  // the writers before the bag closes
    bag.close();
  } catch (const dvio::Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: writing the bag failed ({}).", path, e.what()));
  }
}

}  // namespace dvio::sources
