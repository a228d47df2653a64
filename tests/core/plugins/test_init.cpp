// Test-only initializer: the true state is at rest, level, at the origin; initializes after
// `after` seconds of IMU data.
#include "dvio/plugin.hpp"

namespace {
class TestInit final : public dvio::Plugin, public dvio::Initializer {
 public:
  dvio::PluginInfo info() const override { return {"testinit", "1", "test initializer", {dvio::Role::Initializer}}; }
  void declare(dvio::ParamSchema& s) const override { s.add("after", 0.5, "s", "initialize after this much data"); }
  void configure(const dvio::Params& p, dvio::Kernel&) override { after_ = p.get<double>("after"); }
  dvio::Initializer* asInitializer() override { return this; }
  void addImu(const dvio::ImuSample& s) override {
    if (first_ < 0) first_ = s.t;
    last_ = s.t;
  }
  std::optional<dvio::InitialState> tryInitialize() override {
    if (first_ < 0 || last_ - first_ < after_) return std::nullopt;
    dvio::InitialState st;
    st.t = last_;
    st.P = Eigen::Matrix<double, 15, 15>::Identity() * 1e-10;
    st.method = "test";
    return st;
  }

 private:
  double after_ = 0.5, first_ = -1.0, last_ = -1.0;
};
}  // namespace

DVIO_PLUGIN_EXPORT(TestInit)
