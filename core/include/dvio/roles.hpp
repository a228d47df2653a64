// The explicit plugin roles besides "sensor update" (Plugin::onMeasurement): clone policy, feature
// refiner and initializer.  A plugin takes a role by returning itself from Plugin::asXxx().
#pragma once

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dvio/measurement.hpp"
#include "dvio/state.hpp"
#include "dvio/visibility.hpp"

namespace dvio {

class Kernel;

// ---------------------------------------------------------------- clone policy
/// What the visual front end saw in a new frame, for the clone policy's decision.
struct FrameSummary {
  double t = 0.0;
  int tracked = 0;          ///< features in this frame
  int previous = 0;         ///< features in the previous frame
  int lost = 0;             ///< features of the previous frame not in this one
};

/// Which clone leaves the window and which clones' measurements its features are updated with.
struct MarginalizationPlan {
  double remove_time = 0.0;                 ///< clone to marginalize
  std::vector<double> measurement_times;    ///< clones whose measurements the update uses (empty: all)
};

/// Decides which frames become clones and how the window is shrunk (paper §III.F).
class DVIO_VISIBLE ClonePolicy {
 public:
  virtual ~ClonePolicy() = default;
  /// Called for every new frame after tracking; true: the kernel clones the pose at f.t.
  virtual bool acceptFrame(const FrameSummary& f, const State& s) = 0;
  /// Called while the window is over capacity; returns what to do with the oldest clone.
  virtual bool needsMarginalization(const State& s) const = 0;
  virtual MarginalizationPlan planMarginalization(const State& s) = 0;
};

// ---------------------------------------------------------------- feature refiner
/// A triangulated feature just before its MSCKF update.
struct FeatureEstimate {
  long id = 0;
  Vec3 p_G = Vec3::Zero();                          ///< position in the global frame
  double anchor_time = 0.0;                         ///< clone used as anchor
  std::map<double, Eigen::Vector2d> observations;   ///< clone time -> normalized (u, v)
  bool refined = false;                             ///< set by a refiner that changed p_G
  std::string refined_by;
};

/// Gets every triangulated feature before its update (the DVL enhancer, paper §IV).
class DVIO_VISIBLE FeatureRefiner {
 public:
  virtual ~FeatureRefiner() = default;
  /// May change f.p_G; returns true when it did.
  virtual bool refine(FeatureEstimate& f, const State& s, const Kernel& k) = 0;
};

// ---------------------------------------------------------------- initializer
struct InitialState {
  double t = 0.0;
  Quat q_ItoG = Quat::Identity();
  Vec3 p = Vec3::Zero(), v = Vec3::Zero(), bg = Vec3::Zero(), ba = Vec3::Zero();
  Eigen::Matrix<double, 15, 15> P = Eigen::Matrix<double, 15, 15>::Identity();
  std::string method;                       ///< e.g. "static", "dvl-aided"
  std::map<std::string, double> references;  ///< e.g. "pressure_reference_pa"
};

/// Produces the initial state from the first IMU samples and measurements.
class DVIO_VISIBLE Initializer {
 public:
  virtual ~Initializer() = default;
  virtual void addImu(const ImuSample& s) = 0;
  /// Subscribed measurements arrive through Plugin::onMeasurement until this returns a state.
  virtual std::optional<InitialState> tryInitialize() = 0;
};

}  // namespace dvio
