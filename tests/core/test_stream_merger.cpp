// StreamMerger: the one merge of the streams (core/runtime/include/dvio/runtime/stream_merger.hpp).
// The case that made two rules disagree before issue 25: a DVL with an estimated time offset of
// +0.2 s beside a pressure sensor without one.  By stamp the DVL sample of 10.0 s comes before the
// pressure sample of 10.1 s; by processing time (10.2 s against 10.1 s) after it.  The merger
// orders by processing time in both phases: for the initializer's streams alone and for all.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "dvio/runtime/dataset_io.hpp"
#include "dvio/runtime/stream_merger.hpp"

using namespace dvio;

namespace {
/// A subscriber whose DVL clock has an estimated offset: processing time = stamp + dvl_shift for a
/// DVL sample, the stamp for anything else.
class ShiftedSensor final : public Plugin {
 public:
  explicit ShiftedSensor(double dvl_shift) : shift_(dvl_shift) {}
  PluginInfo info() const override { return {"shifted", "1", "test sensor", {Role::SensorUpdate}}; }
  void declare(ParamSchema&) const override {}
  void configure(const Params&, Kernel&) override {}
  double processingTime(const Measurement& m) const override { return m.t + (m.type == mtype::kDvl ? shift_ : 0.0); }

 private:
  double shift_;
};

std::shared_ptr<const Dataset> dvlBesidePressure() {
  auto ds = std::make_shared<Dataset>();
  ds->source = "test:merge";
  for (double t : {10.0, 11.0}) ds->streams["dvl"].push_back(std::make_shared<DvlVelocity>(t, Vec3::Zero(), true));
  for (double t : {10.1, 11.1}) ds->streams["pressure"].push_back(std::make_shared<PressureReading>(t, 101325.0));
  return ds;
}

struct Delivered {
  std::string type;
  double stamp, due;
};

/// A merger of the given subscriptions of one source, opened in this order.
StreamMerger mergerOf(const Source& src, const std::vector<std::pair<Plugin*, std::string>>& subs) {
  StreamMerger merger;
  for (const auto& [plugin, type] : subs) merger.open(*plugin, type, src.openStream(type));
  return merger;
}

/// The order the dvl-beside-pressure streams are due in, with a +0.2 s DVL offset.
void expectProcessingTimeOrder(const std::vector<Delivered>& got) {
  ASSERT_EQ(got.size(), 4u);
  // By stamp it would be dvl 10.0, pressure 10.1, dvl 11.0, pressure 11.1.
  const std::vector<std::string> order{"pressure", "dvl", "pressure", "dvl"};
  const std::vector<double> due{10.1, 10.2, 11.1, 11.2};
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].type, order[i]) << i;
    EXPECT_DOUBLE_EQ(got[i].due, due[i]) << i;
  }
  EXPECT_DOUBLE_EQ(got[1].stamp, 10.0);  // the DVL sample itself is unchanged: only its due time moves
}

std::vector<Delivered> drain(StreamMerger& merger, const Plugin* only = nullptr) {
  std::vector<Delivered> out;
  double due = 0.0;
  while (Subscription* s = merger.next(due, only)) {
    const MeasurementPtr m = s->pop();
    out.push_back({s->type, m->t, due});
  }
  return out;
}
}  // namespace

TEST(StreamMerger, AnEstimatedDvlTimeOffsetOrdersByProcessingTimeNotByStamp) {
  // The run loop: every stream, whoever subscribes.
  const SourcePtr src = memorySource(dvlBesidePressure());
  ShiftedSensor dvl(0.2), pressure(0.2);
  StreamMerger merger = mergerOf(*src, {{&dvl, "dvl"}, {&pressure, "pressure"}});
  expectProcessingTimeOrder(drain(merger));
}

TEST(StreamMerger, TheInitializersStreamsFollowTheSameRule) {
  // The initialization: only the initializer's streams (next(due, only)).  It takes both the DVL
  // and the pressure, as the two sensors above, and gets them in the loop's order; a sensor
  // plugin's stream is left for the loop.
  const SourcePtr src = memorySource(dvlBesidePressure());
  ShiftedSensor init(0.2), other(0.2);
  StreamMerger merger = mergerOf(*src, {{&init, "dvl"}, {&other, "pressure"}, {&init, "pressure"}});
  expectProcessingTimeOrder(drain(merger, &init));
  double due = 0.0;
  Subscription* s = merger.next(due);
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->plugin, &other);
  EXPECT_DOUBLE_EQ(due, 10.1);
}

TEST(StreamMerger, TiesGoToTheFirstSubscriptionAndTheGapThresholdComesFromTheRate) {
  auto ds = std::make_shared<Dataset>();
  for (int i = 0; i < 60; ++i) {
    ds->streams["dvl"].push_back(std::make_shared<DvlVelocity>(i * 0.2, Vec3::Zero(), true));
    ds->streams["pressure"].push_back(std::make_shared<PressureReading>(i * 0.2, 101325.0));
  }
  const SourcePtr src = memorySource(ds);
  ShiftedSensor a(0.0), b(0.0);
  StreamMerger merger = mergerOf(*src, {{&a, "pressure"}, {&b, "dvl"}});
  double due = 0.0;
  EXPECT_EQ(merger.next(due)->type, "pressure");
  // 5 Hz: ten periods are 2 s (above the 1 s floor).
  EXPECT_NEAR(merger.subscriptions()[1].gaps.threshold(), 2.0, 1e-9);
  EXPECT_EQ(merger.subscriptions()[1].ahead.size(), StreamMerger::kLookAhead);
  EXPECT_TRUE(merger.anyFor(b));
}
