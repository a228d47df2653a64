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
class ShiftedSensor final : public Plugin {
 public:
  explicit ShiftedSensor(double shift) : shift_(shift) {}
  PluginInfo info() const override { return {"shifted", "1", "test sensor", {Role::SensorUpdate}}; }
  void declare(ParamSchema&) const override {}
  void configure(const Params&, Kernel&) override {}
  double processingTime(const Measurement& m) const override { return m.t + shift_; }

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
  const SourcePtr src = memorySource(dvlBesidePressure());
  ShiftedSensor dvl(0.2), pressure(0.0);
  StreamMerger merger;
  merger.open(dvl, "dvl", src->openStream("dvl"));
  merger.open(pressure, "pressure", src->openStream("pressure"));
  const std::vector<Delivered> got = drain(merger);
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

TEST(StreamMerger, OneSubscribersStreamsFollowTheSameRule) {
  // The initialization merges only the initializer's streams (next(due, only)); with the
  // initializer taking both, the order is the one of the run loop above.
  const SourcePtr src = memorySource(dvlBesidePressure());
  ShiftedSensor init(0.0), other(0.0);
  StreamMerger merger;
  merger.open(init, "dvl", src->openStream("dvl"));
  merger.open(other, "pressure", src->openStream("pressure"));
  const std::vector<Delivered> mine = drain(merger, &init);
  ASSERT_EQ(mine.size(), 2u);
  EXPECT_EQ(mine[0].type, "dvl");
  EXPECT_EQ(mine[1].type, "dvl");
  // What the initializer left is still there for the loop.
  double due = 0.0;
  Subscription* s = merger.next(due);
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->type, "pressure");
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
  StreamMerger merger;
  merger.open(a, "pressure", src->openStream("pressure"));
  merger.open(b, "dvl", src->openStream("dvl"));
  double due = 0.0;
  EXPECT_EQ(merger.next(due)->type, "pressure");
  // 5 Hz: ten periods are 2 s (above the 1 s floor).
  EXPECT_NEAR(merger.subscriptions()[1].gaps.threshold(), 2.0, 1e-9);
  EXPECT_EQ(merger.subscriptions()[1].ahead.size(), StreamMerger::kLookAhead);
  EXPECT_TRUE(merger.anyFor(b));
}
