// dvio::testing::TestKernel (dvio/testing/test_kernel.hpp): the Kernel interface on the production
// FilterCore, for plugin tests.
#include "dvio/testing/test_kernel.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "dvio/error.hpp"
#include "dvio/runtime/filter_core.hpp"
#include "dvio/runtime/propagator.hpp"

namespace dvio {
KernelAccess kernelAccessForTests() { return KernelAccess(); }
}  // namespace dvio

namespace dvio::testing {


LoadedPlugin loadPlugin(const std::string& path) {
  LoadedPlugin lp;
  lp.lib.load(path);
  if (!lp.lib.has("dvio_plugin_abi") || !lp.lib.has("dvio_plugin_create"))
    throw Error(path + ": not a dvio plugin (no dvio_plugin_abi / dvio_plugin_create)");
  const int abi = lp.lib.get_alias<int()>("dvio_plugin_abi")();
  if (abi != DVIO_SDK_ABI_MAJOR)
    throw Error(fmt::format("{}: built against dvio SDK ABI {} but this is ABI {}", path, abi, DVIO_SDK_ABI_MAJOR));
  lp.plugin.reset(lp.lib.get_alias<Plugin*()>("dvio_plugin_create")());
  return lp;
}

struct TestKernel::Impl {
  explicit Impl(const TestKernel::Options& o) : options(o), core(o.noise, o.gravity, filterOptions(o)) {}
  static FilterOptions filterOptions(const TestKernel::Options& o) {
    FilterOptions f;
    f.chi2_percentile = o.chi2_percentile;
    f.chi2_multiplier = o.chi2_multiplier;
    f.fej = o.fej;
    f.gravity = o.gravity;
    // A test drives one plugin: the run's divergence bounds do not apply.
    f.max_velocity = 1e9;
    f.max_position_sigma = 1e12;
    return f;
  }
  TestKernel::Options options;
  FilterCore core;
  std::vector<ImuSample> imu;
  bool have_imu = false;
};

TestKernel::TestKernel() : TestKernel(Options{}) {}

TestKernel::TestKernel(const Options& options) : impl_(std::make_unique<Impl>(options)) {
  meta_.gravity = options.gravity;
  setImuState(0.0, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
}

TestKernel::~TestKernel() = default;

const State& TestKernel::state() const { return impl_->core.state(); }
State& TestKernel::mutableState() { return impl_->core.state(); }
double TestKernel::gravity() const { return impl_->options.gravity; }

ImuReading TestKernel::imuAt(double t) const {
  if (imu_fn_) return imu_fn_(t);
  if (impl_->imu.empty()) return ImuReading{t, Vec3::Zero(), Vec3::Zero()};
  size_t cursor = 0;
  const ImuSample s = ImuPropagator::interpolate(impl_->imu, t, cursor);
  return ImuReading{t, s.w, s.a};
}

void TestKernel::subscribe(Plugin& who, const std::string& type) {
  (void)who;
  subscriptions.push_back(type);
}

void TestKernel::setupNote(const Plugin& who, const std::string& line) {
  setup_notes.push_back(who.instanceName() + ": " + line);
}
void TestKernel::summaryWarning(const Plugin& who, const std::string& message) {
  summary_warnings.push_back(who.instanceName() + ": " + message);
}
void TestKernel::resetPrior(const VariableConstPtr& v, const Eigen::VectorXd& value, const Eigen::MatrixXd& P0) {
  impl_->core.resetPrior(v, value, P0);
}

void TestKernel::setValue(const VariableConstPtr& v, const Eigen::VectorXd& value) {
  const VariablePtr w = v ? impl_->core.state().mutableVariable(kernelAccessForTests(), *v) : nullptr;
  if (!w) throw Error("TestKernel::setValue: the variable is not in the state");
  w->setValueVector(kernelAccessForTests(), value);
}

void TestKernel::registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0) {
  impl_->core.registerVariable(v, P0);
  registered.push_back(v->name());
}

void TestKernel::registerCalibration(const Plugin& who, const CalibrationKey& key, const VariablePtr& v,
                                     const Eigen::MatrixXd& P0) {
  impl_->core.registerCalibration(who.instanceName(), key, v, P0);
  registered.push_back(v->name());
}

std::shared_ptr<const CalibrationSlot> TestKernel::bindCalibrationSlot(const Plugin& who, const CalibrationKey& key,
                                                                      const CalibrationUse& use) {
  return impl_->core.bindCalibration(who.instanceName(), key, use);
}

VariableConstPtr TestKernel::calibration(const CalibrationKey& key) const { return impl_->core.calibration(key); }
std::string TestKernel::calibrationOwner(const CalibrationKey& key) const {
  return impl_->core.calibrationOwner(key);
}

UpdateResult TestKernel::update(const Linearization& lin, const UpdateOptions& options) {
  last_.who = options.who;
  last_.variables = lin.variables();
  last_.H = lin.H();
  last_.r = lin.r();
  last_.R = lin.R();
  ++updates;
  if (record_only_) {
    last_.result = UpdateResult{};
    return last_.result;
  }
  last_.result = impl_->core.update(lin, options);
  return last_.result;
}

PoseVarConstPtr TestKernel::cloneCurrent() { return impl_->core.cloneCurrent(); }

PoseVarConstPtr TestKernel::offerFrame(const FrameSummary& frame, int max_clones) {
  return impl_->core.offerFrame(clone_policy_, frame, max_clones);
}

int TestKernel::shrinkWindow(const std::function<void(const MarginalizationPlan&, const PoseVar&)>& update) {
  // on_marginalize sees each clone before it leaves, as with marginalize().
  return impl_->core.shrinkWindow(clone_policy_, [&](const MarginalizationPlan& plan, const PoseVar& leaving) {
    if (update) update(plan, leaving);
    if (on_marginalize) on_marginalize(state().clone(leaving.time()));
  });
}

void TestKernel::marginalize(const VariableConstPtr& v) {
  if (on_marginalize) on_marginalize(v);
  impl_->core.marginalize(v);
}

void TestKernel::configure(Plugin& plugin, const std::string& instance,
                           const std::map<std::string, ParamValue>& overrides) {
  configureOnly(plugin, instance, overrides);
  plugin.bind(*this);
}

void TestKernel::configureOnly(Plugin& plugin, const std::string& instance,
                               const std::map<std::string, ParamValue>& overrides) {
  const Params params = makeParams(plugin, instance, overrides);
  plugin.setInstanceName(instance);
  plugin.configure(params, *this);
}

void TestKernel::deliver(Plugin& plugin, const Measurement& m) {
  const double t = plugin.processingTime(m);
  if (t > state().time) propagateTo(t);
  plugin.onMeasurement(m, *this);
}

void TestKernel::setImuState(double t, const Quat& q, const Vec3& p, const Vec3& v, const Vec3& bg, const Vec3& ba,
                             double sigma) {
  State& s = impl_->core.state();
  // FilterCore::initialize sets the values and first estimates and the IMU block; the IMU rows of
  // the rest are cleared so that the IMU is uncorrelated with the calibration.
  Eigen::MatrixXd& P = s.mutableCovariance(kernelAccessForTests());
  P.topRows(15).setZero();
  P.leftCols(15).setZero();
  impl_->core.initialize(t, q, p, v, bg, ba, Eigen::Matrix<double, 15, 15>::Identity() * sigma * sigma);
}

void TestKernel::setImu(std::vector<ImuSample> samples) {
  impl_->imu = std::move(samples);
  impl_->core.setImu(&impl_->imu);
}

void TestKernel::propagateTo(double t) {
  if (impl_->imu.empty()) {
    // No IMU: hold the state (a test of a sensor model at a fixed vehicle state).
    impl_->core.state().time = std::max(impl_->core.state().time, t);
    return;
  }
  impl_->core.propagateTo(t);
}

}  // namespace dvio::testing
