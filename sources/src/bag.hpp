// ROS1 bags: the source (reading) and the writer (`dvio convert --to bag`).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dvio/runtime/source.hpp"
#include "ros_msg.hpp"

namespace dvio::sources {

struct BagTopic {
  std::string topic, type, definition;
  std::uint64_t count = 0;
  std::int64_t first_receive_ns = 0, last_receive_ns = 0;
};

class BagSource final : public Source {
 public:
  BagSource(const std::string& path, const SourceOptions& options);
  ~BagSource() override;
  const std::string& uri() const override;
  std::string kind() const override { return "ROS1 bag"; }
  const DatasetMeta& meta() const override;
  std::string directory() const override;
  std::vector<StreamInfo> streams() const override;
  ImuReaderPtr openImu() const override;
  StreamReaderPtr openStream(const std::string& type) const override;
  std::vector<StampedPose> groundtruth() const override;
  std::vector<std::string> warnings() const override;

  const std::vector<BagTopic>& topics() const;
  std::map<std::string, std::string> bindings() const;  ///< stream -> topic

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dvio::sources
