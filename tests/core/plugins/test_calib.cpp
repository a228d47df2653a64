// Test-only plugin for the two-phase life cycle (configure -> bind): it may register the extrinsic
// rotation of a sensor frame in configure(), as a rotation or, wrongly, as a 3-vector, and may
// bind that calibration in bind(), as optional or required.  Its report says what it bound.
#include <memory>
#include <string>

#include "dvio/error.hpp"
#include "dvio/plugin.hpp"

namespace {
class TestCalib final : public dvio::Plugin {
 public:
  dvio::PluginInfo info() const override {
    return {"testcalib", "1.0.0", "test-only plugin: registers and binds a calibration", {dvio::Role::SensorUpdate}};
  }
  void declare(dvio::ParamSchema& s) const override {
    s.add("frame", "dvl", "sensor frame of the extrinsic rotation it registers or binds");
    s.add("register_as", "none", "registers the extrinsic rotation of `frame` as a rotation, a vec3, or not",
          {"none", "rotation", "vec3"});
    s.add("bind", "none", "binds the extrinsic rotation of `frame` (a RotationVar): optional, required or not",
          {"none", "optional", "required"});
    s.add("expected_owner", "dvl_velocity", "the plugin a required calibration is expected from");
  }
  void configure(const dvio::Params& p, dvio::Kernel& k) override {
    frame_ = p.get<std::string>("frame");
    bind_ = p.get<std::string>("bind");
    expected_owner_ = p.get<std::string>("expected_owner");
    const std::string as = p.get<std::string>("register_as");
    const dvio::CalibrationKey key{dvio::CalibrationKind::ExtrinsicRotation, frame_};
    if (as == "rotation")
      k.registerCalibration(*this, key, std::make_shared<dvio::RotationVar>(instanceName() + ".R"),
                            Eigen::Matrix3d::Identity() * 1e-4);
    else if (as == "vec3")
      k.registerCalibration(*this, key, std::make_shared<dvio::Vec3Var>(instanceName() + ".R"),
                            Eigen::Matrix3d::Identity() * 1e-4);
  }
  void bind(dvio::Kernel& k) override {
    const dvio::CalibrationKey key{dvio::CalibrationKind::ExtrinsicRotation, frame_};
    if (bind_ == "optional") ref_ = k.bindCalibration<dvio::RotationVar>(*this, key);
    if (bind_ == "required") ref_ = k.requireCalibration<dvio::RotationVar>(*this, key, expected_owner_);
    bound_ = bind_ != "none";
  }
  void finish(dvio::Kernel& k) override {
    k.report(instanceName(), "bound", bound_ ? 1.0 : 0.0);
    k.report(instanceName(), "estimated", ref_.estimated() ? 1.0 : 0.0);
    // The reference is the registered variable itself: its name is the owner's.
    k.report(instanceName(), "owner_is_named", ref_.estimated() && ref_->name() == ref_.owner() + ".R" ? 1.0 : 0.0);
  }

 private:
  std::string frame_, bind_, expected_owner_;
  dvio::CalibrationRef<dvio::RotationVar> ref_;
  bool bound_ = false;
};
}  // namespace

DVIO_PLUGIN_EXPORT(TestCalib)
