// Vehicle trajectories for the simulator (issue 3, item 2; PRODUCT.md §6).
//
// A Trajectory is the IMU's pose in G and its exact derivatives, from which the sensors are
// synthesised: the IMU reads ^I ω and R^T (a - g); the DVL reads paper Eq. 5 from v and ω.
//  * PlannedTrajectory: the `icewater` experiment after the paper's §V — a list of maneuvers
//    (hover, rise, straight transect, turn) built from C2 polynomial pieces, plus small sinusoidal
//    roll, pitch, yaw wobble, sway and heave faded in after the start.
//  * PoseFileTrajectory: a C2 B-spline on SO(3) x R^3 through a TUM pose file, moved so that it
//    starts at the origin of G with zero yaw (docs/conventions.md).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dvio/math.hpp"
#include "dvio/measurement.hpp"
#include "dvio/sim/spline.hpp"

namespace dvio::sim {

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  virtual double startTime() const = 0;
  virtual double endTime() const = 0;
  /// Everything at once (the sensors need pose, v, a and ω of the same instant).
  virtual KinematicState state(double t) const = 0;

  StampedPose pose(double t) const {
    const KinematicState s = state(t);
    return {t, s.p, s.q};
  }
  Vec3 velocity(double t) const { return state(t).v; }         ///< ^G v_I
  Vec3 acceleration(double t) const { return state(t).a; }     ///< ^G a_I
  Vec3 angularVelocity(double t) const { return state(t).w; }  ///< ^I ω (body frame)
};
using TrajectoryPtr = std::shared_ptr<const Trajectory>;

// ------------------------------------------------------------------ planned (icewater)

/// One maneuver of the plan.  Every maneuver starts and ends at rest (a piloted ROV), so the
/// pieces join with zero rate and acceleration and the whole curve is C2.
struct Maneuver {
  enum class Kind { Hover, Rise, Transect, Turn };
  Kind kind = Kind::Hover;
  double value = 0.0;  ///< hover: s; rise: m (+ up); transect: m along the heading; turn: degrees (+ left)
  int yaml_line = 0;   ///< line in the scenario file (for error messages)
};

/// A sinusoid A sin(2π t / period + phase).
struct Sinusoid {
  double amplitude = 0.0;  ///< rad for angles, m for sway/heave
  double period = 10.0;    ///< s
  double phase = 0.0;      ///< rad
};

struct PlanParams {
  std::vector<Maneuver> plan;
  double speed = 0.4;           ///< m/s, cruise speed along transects
  double accel_time = 5.0;      ///< s, to reach cruise speed (and to stop)
  double vertical_speed = 0.1;  ///< m/s, peak rate of a rise
  double turn_rate_deg = 8.0;   ///< deg/s, peak yaw rate of a turn
  // Small motion on top of the plan (PRODUCT.md §6: roll/pitch of a few degrees, slight sway).
  Sinusoid roll, pitch, yaw, sway, heave;
  double motion_fade_in = 10.0;  ///< s: the sinusoids grow from 0 (min-jerk envelope) so t = 0 is at rest
  /// s of exact rest before the fade-in starts: the window of a static initialization (gyro mean =
  /// bias).  0: the fade-in starts at t = 0, when the vehicle already turns at ~1e-3 rad/s by t = 2 s.
  double rest_at_start = 0.0;
};

class PlannedTrajectory final : public Trajectory {
 public:
  explicit PlannedTrajectory(const PlanParams& p);
  double startTime() const override { return 0.0; }
  double endTime() const override { return end_; }
  KinematicState state(double t) const override;

  /// Durations of each maneuver (for tests and the summary).
  struct Segment {
    Maneuver::Kind kind;
    double t0, t1;
  };
  const std::vector<Segment>& segments() const { return segments_; }

 private:
  PlanParams p_;
  PiecewisePolynomial x_, y_, z_, yaw_;
  std::vector<Segment> segments_;
  double end_ = 0.0;
};

// ------------------------------------------------------------------ pose file

struct PoseFileParams {
  std::string path;        ///< TUM file (t x y z qx qy qz qw)
  double knot_spacing = 0.1;  ///< s between spline control poses (larger: smoother)
};

class PoseFileTrajectory final : public Trajectory {
 public:
  /// Fits the spline to `poses` (time-sorted, at least 4 distinct times).  Times are shifted so the
  /// trajectory starts at t = 0; the poses are moved rigidly so that the curve starts at the
  /// origin of G with yaw 0.  `source` names the file in error messages.
  PoseFileTrajectory(const std::vector<StampedPose>& poses, double knot_spacing, const std::string& source);
  double startTime() const override { return 0.0; }
  double endTime() const override { return end_; }
  KinematicState state(double t) const override;
  /// Mean z of the trajectory in G (the ice is placed above it).
  double meanZ() const { return mean_z_; }
  /// Time shift applied: t_here = t_file - timeShift().
  double timeShift() const { return t_shift_; }

 private:
  std::unique_ptr<Se3BSpline> spline_;
  double t_spline0_ = 0.0, end_ = 0.0, mean_z_ = 0.0, t_shift_ = 0.0;
};

}  // namespace dvio::sim
