// Streaming sources: the in-memory source, the bounded IMU buffer, and reading a whole source into
// memory (docs/dataset.md "Sources"; the registry of source kinds: source_registry.cpp).
#include "dvio/runtime/source.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "dvio/error.hpp"

namespace dvio {

namespace fs = std::filesystem;

bool Source::has(const std::string& type) const { return info(type).has_value(); }

std::function<bool(StampedPose&)> Source::groundtruthStream() const {
  auto all = std::make_shared<const std::vector<StampedPose>>(groundtruth());
  auto next = std::make_shared<std::size_t>(0);
  return [all, next](StampedPose& p) {
    if (*next >= all->size()) return false;
    p = (*all)[(*next)++];
    return true;
  };
}

std::optional<StreamInfo> Source::info(const std::string& type) const {
  for (auto& s : streams())
    if (s.type == type) return s;
  return std::nullopt;
}

// ------------------------------------------------------------------ in memory
namespace {

class VectorImuReader final : public ImuReader {
 public:
  VectorImuReader(const std::vector<ImuSample>* v, std::shared_ptr<const void> keep) : v_(v), keep_(std::move(keep)) {}
  bool next(ImuSample& s) override {
    if (i_ >= v_->size()) return false;
    s = (*v_)[i_++];
    return true;
  }

 private:
  const std::vector<ImuSample>* v_;
  std::shared_ptr<const void> keep_;
  size_t i_ = 0;
};

class MemorySource final : public Source {
 public:
  explicit MemorySource(std::shared_ptr<const Dataset> ds) : ds_(std::move(ds)) {}
  std::string kind() const override { return "in-process dataset"; }
  const std::string& uri() const override { return ds_->source; }
  const DatasetMeta& meta() const override { return ds_->meta; }
  std::string directory() const override { return ds_->directory; }
  std::vector<StreamInfo> streams() const override {
    std::vector<StreamInfo> out;
    StreamInfo imu{kImuStream, "memory", "memory", static_cast<long>(ds_->imu.size())};
    if (!ds_->imu.empty()) {
      imu.first = ds_->imu.front().t;
      imu.last = ds_->imu.back().t;
    }
    out.push_back(imu);
    for (const auto& [type, v] : ds_->streams) {
      StreamInfo s{type, "memory", "memory", static_cast<long>(v.size())};
      if (!v.empty()) {
        s.first = v.front()->t;
        s.last = v.back()->t;
      }
      out.push_back(s);
    }
    return out;
  }
  ImuReaderPtr openImu() const override { return vectorImuReader(&ds_->imu, ds_); }
  StreamReaderPtr openStream(const std::string& type) const override {
    auto it = ds_->streams.find(type);
    if (it == ds_->streams.end()) return nullptr;
    return std::make_unique<VectorStreamReader>(&it->second, ds_);
  }
  std::vector<StampedPose> groundtruth() const override { return ds_->groundtruth; }

 private:
  std::shared_ptr<const Dataset> ds_;
};

}  // namespace

ImuReaderPtr vectorImuReader(const std::vector<ImuSample>* v, std::shared_ptr<const void> keep) {
  return std::make_unique<VectorImuReader>(v, std::move(keep));
}

SourcePtr memorySource(std::shared_ptr<const Dataset> ds) { return std::make_unique<MemorySource>(std::move(ds)); }

// ------------------------------------------------------------------ plugin streams
StreamReaderPtr openPluginStream(const Source& src, const MeasurementReader& r) {
  if (StreamReaderPtr s = src.openStream(r.type)) return s;
  const std::string dir = src.directory();
  if (dir.empty()) {
    if (r.required)
      throw InputError(fmt::format("{}: an in-process dataset has no '{}' stream (file {}) that a plugin needs.",
                                   src.uri(), r.type, r.file));
    return nullptr;
  }
  const fs::path p = fs::path(dir) / r.file;
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) {
    if (r.required)
      throw InputError(fmt::format("{}: file not found (needed for measurement type '{}').", p.string(), r.type));
    return nullptr;
  }
  if (r.open) {
    StreamReaderPtr s = r.open(p.string(), src.meta());
    if (!s) throw Error(fmt::format("the reader of '{}' returned no stream for {}", r.type, p.string()));
    return s;
  }
  std::vector<MeasurementPtr> ms = r.read(p.string(), src.meta());
  std::stable_sort(ms.begin(), ms.end(), [](const MeasurementPtr& a, const MeasurementPtr& b) { return a->t < b->t; });
  Origin o;
  o.file = std::make_shared<const std::string>(p.string());
  return std::make_unique<VectorStreamReader>(std::move(ms), o);
}

Dataset readAll(const Source& src, const std::vector<MeasurementReader>& extra_readers) {
  Dataset ds;
  ds.source = src.uri();
  ds.directory = src.directory();
  ds.meta = src.meta();
  {
    ImuReaderPtr r = src.openImu();
    ImuSample s;
    while (r->next(s)) ds.imu.push_back(s);
  }
  for (const StreamInfo& info : src.streams()) {
    if (info.type == kImuStream) continue;
    StreamReaderPtr r = src.openStream(info.type);
    if (!r) continue;
    auto& out = ds.streams[info.type];
    while (MeasurementPtr m = r->next()) out.push_back(std::move(m));
  }
  for (const MeasurementReader& rd : extra_readers) {
    if (ds.streams.count(rd.type)) continue;
    StreamReaderPtr r = openPluginStream(src, rd);
    auto& out = ds.streams[rd.type];  // an empty stream when an optional file is missing
    if (!r) continue;
    while (MeasurementPtr m = r->next()) out.push_back(std::move(m));
  }
  ds.groundtruth = src.groundtruth();
  return ds;
}

// ------------------------------------------------------------------ IMU buffer
ImuBuffer::ImuBuffer(ImuReaderPtr reader, double history_s) : reader_(std::move(reader)), history_(history_s) {
  if (!reader_) done_ = true;
}

bool ImuBuffer::readOne() {
  if (done_) return false;
  ImuSample s;
  if (!reader_->next(s)) {
    done_ = true;
    return false;
  }
  buf_.push_back(s);
  return true;
}

void ImuBuffer::fill(double t) {
  while (!done_ && (buf_.empty() || buf_.back().t < t))
    if (!readOne()) break;
}

bool ImuBuffer::get(size_t i, ImuSample& s) {
  if (i < base_) throw Error(fmt::format("IMU sample {} was requested after the buffer released it", i));
  while (i - base_ >= buf_.size())
    if (!readOne()) return false;
  s = buf_[i - base_];
  return true;
}

size_t ImuBuffer::release(double t) {
  const double keep_from = t - history_;
  // First sample to keep: the last one at or before keep_from (interpolation needs it).
  size_t n = 0;
  const auto it = std::upper_bound(buf_.begin(), buf_.end(), keep_from,
                                   [](double v, const ImuSample& s) { return v < s.t; });
  const size_t after = static_cast<size_t>(it - buf_.begin());
  n = after > 0 ? after - 1 : 0;
  // In batches: erasing the front is O(size), done once per half buffer it is O(1) per sample.
  if (n < 1024 || n < buf_.size() / 2) return 0;
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(n));
  base_ += n;
  return n;
}

}  // namespace dvio
