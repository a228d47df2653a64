// Issue 25 item 5: the SDK's sensor-plugin base (dvio/sensor_plugin.hpp) carries a plugin's info,
// its counters and their report at the end of the run, and the cast of a measurement to its type.
#include <gtest/gtest.h>

#include <string>

#include "dvio/error.hpp"
#include "dvio/sensor_plugin.hpp"
#include "dvio/testing/test_kernel.hpp"

using namespace dvio;

namespace {

/// A depth sensor in a few lines: a pressure is its depth (m) times 1e4 Pa; a non-positive one is
/// invalid; the update observes the IMU's z.
class DepthSensor final : public SensorPlugin {
 public:
  DepthSensor() : SensorPlugin({"depth_sensor", "0.1.0", "a test sensor", {Role::SensorUpdate}}) {}
  void declare(ParamSchema&) const override {}
  void configure(const Params&, Kernel& k) override {
    k.subscribe(*this, mtype::kPressure);
    lin_.reset(1);
  }
  void onMeasurement(const Measurement& m, Kernel& k) override {
    const PressureReading& p = as<PressureReading>(m);
    ++counts_.received;
    if (!(p.pascal > 0.0)) {
      ++invalid_;
      return;
    }
    lin_.reset(1);
    lin_.add(k.state().imu.p, Eigen::RowVector3d(0.0, 0.0, 1.0));
    lin_.residual()(0) = p.pascal * 1e-4 - k.state().imu.p->value().z();
    lin_.noise()(0, 0) = 0.01;
    UpdateOptions o;
    o.who = instanceName();
    const UpdateResult res = k.update(lin_, o);
    if (counts_.count(res)) ++sum_;
    gate_.count(res);
  }

 private:
  void summarize(Kernel& k) override { report(k, "summarized_after", static_cast<double>(sum_)); }
  Linearization lin_;
  UpdateCounts counts_{*this};
  Counter invalid_{*this, "invalid"};
  GateCounts gate_{*this, "gate_passed", "gate_failed"};
  long sum_ = 0;
};

PressureReading reading(double pa) { return PressureReading(0.0, pa); }

}  // namespace

TEST(SensorPlugin, CarriesTheInfoItWasGiven) {
  const DepthSensor s;
  const PluginInfo i = s.info();
  EXPECT_EQ(i.name, "depth_sensor");
  EXPECT_EQ(i.version, "0.1.0");
  EXPECT_EQ(i.description, "a test sensor");
  ASSERT_EQ(i.roles.size(), 1u);
  EXPECT_EQ(i.roles[0], Role::SensorUpdate);
}

TEST(SensorPlugin, CountersKeepTheirDeclarationOrderAndFinishReportsThemThenTheSummary) {
  dvio::testing::TestKernel k;
  DepthSensor s;
  k.configure(s, "depth");
  k.deliver(s, reading(0.01 * 1e4));  // 1 cm off the state, noise sigma 0.1 m: accepted
  k.deliver(s, reading(50.0 * 1e4));  // 50 m off: the gate rejects it
  k.deliver(s, reading(-1.0));        // invalid
  k.deliver(s, reading(0.0));         // invalid
  k.deliver(s, reading(0.02 * 1e4));  // accepted
  std::vector<std::string> keys;
  for (const auto* c : s.counters()) keys.push_back(c->key());
  EXPECT_EQ(keys, (std::vector<std::string>{"received", "accepted", "rejected", "invalid", "gate_passed", "gate_failed"}));
  s.finish(k);
  EXPECT_EQ(k.reports.at("depth.received"), 5.0);
  EXPECT_EQ(k.reports.at("depth.accepted"), 2.0);
  EXPECT_EQ(k.reports.at("depth.rejected"), 1.0);
  EXPECT_EQ(k.reports.at("depth.invalid"), 2.0);
  EXPECT_EQ(k.reports.at("depth.gate_passed"), 2.0);
  EXPECT_EQ(k.reports.at("depth.gate_failed"), 1.0);
  EXPECT_EQ(k.reports.at("depth.summarized_after"), 2.0);
  EXPECT_EQ(k.reports.size(), 7u);
}

TEST(SensorPlugin, FinishReportsZerosBeforeAnyMeasurement) {
  // finish() also runs after a failed run, possibly before the first measurement.
  dvio::testing::TestKernel k;
  DepthSensor s;
  k.configure(s, "depth");
  s.finish(k);
  EXPECT_EQ(k.reports.at("depth.received"), 0.0);
  EXPECT_EQ(k.reports.at("depth.invalid"), 0.0);
  EXPECT_EQ(k.reports.at("depth.summarized_after"), 0.0);
}

TEST(SensorPlugin, AMeasurementOfAnotherClassIsAnErrorNamingThePluginTheStreamAndBothTypes) {
  dvio::testing::TestKernel k;
  DepthSensor s;
  k.configure(s, "depth");
  const DvlVelocity wrong(0.0, Vec3::Zero(), true);
  try {
    s.onMeasurement(wrong, k);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("plugin 'depth' (depth_sensor)"), std::string::npos) << msg;
    EXPECT_NE(msg.find("dvio::PressureReading"), std::string::npos) << msg;
    EXPECT_NE(msg.find("dvio::DvlVelocity"), std::string::npos) << msg;
    EXPECT_NE(msg.find("stream 'dvl'"), std::string::npos) << msg;
  }
  EXPECT_EQ(k.updates, 0);
}
