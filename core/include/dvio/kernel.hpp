// The services the filter kernel offers a plugin.  This is the whole surface a plugin may touch:
// it reads the state, hands the kernel Jacobians and residuals, and asks it to clone, marginalize
// or register variables.  It never changes the covariance itself, nor a variable: every handle
// the kernel gives back is a pointer to const (SDK ABI 5, state.hpp).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dvio/dataset.hpp"
#include "dvio/error.hpp"
#include "dvio/kalman_step.hpp"
#include "dvio/linearization.hpp"
#include "dvio/log.hpp"
#include "dvio/measurement.hpp"
#include "dvio/roles.hpp"
#include "dvio/state.hpp"
#include "dvio/visibility.hpp"

namespace dvio {

class Plugin;

/// Reader for a measurement file, registered by the plugin that defines the type.  The kernel
/// looks for `file` in the folder of any source that has one (a dataset folder, an EuRoC folder,
/// the folder of a bag), and takes the stream from the source itself when it carries `type`.
struct MeasurementReader {
  std::string type;      ///< stream name the measurements carry
  std::string file;      ///< file name in the source's folder, e.g. "heading.csv"
  bool required = true;  ///< missing file: error (true) or an empty stream (false)
  /// Streaming reader (preferred): opened once per subscription, read lazily in time order, so a
  /// run's memory does not grow with the file.
  std::function<StreamReaderPtr(const std::string& path, const DatasetMeta& meta)> open;
  /// Whole-file reader, used when `open` is empty: the kernel sorts the result by time.
  std::function<std::vector<MeasurementPtr>(const std::string& path, const DatasetMeta& meta)> read;
};

/// What a calibration variable is, so that a plugin can use another plugin's estimate of it
/// without knowing that plugin's instance name: "the extrinsic rotation of sensor frame dvl".
enum class CalibrationKind { ExtrinsicRotation, ExtrinsicTranslation, TimeOffset, Scale };

/// names[e] for an enumeration whose enumerators count 0, 1, ...; "?" outside the table (the
/// one lookup behind toString(CalibrationKind) and toString(Role)).
template <class E, std::size_t N>
const char* enumName(E e, const char* const (&names)[N]) {
  const auto i = static_cast<std::size_t>(e);
  return i < N ? names[i] : "?";
}

/// The kind's name, as error messages say it (in the enumerators' order).
inline const char* toString(CalibrationKind k) {
  static const char* const names[] = {"extrinsic rotation", "extrinsic translation", "time offset", "scale"};
  return enumName(k, names);
}

struct CalibrationKey {
  CalibrationKind kind = CalibrationKind::ExtrinsicRotation;
  std::string frame;  ///< the sensor frame, as in meta.yaml's imu_T_<frame>: "dvl", "cam", ...
  bool operator<(const CalibrationKey& o) const { return kind != o.kind ? kind < o.kind : frame < o.frame; }
  bool operator==(const CalibrationKey& o) const { return kind == o.kind && frame == o.frame; }
  std::string describe() const { return std::string(toString(kind)) + " of sensor frame '" + frame + "'"; }
};

/// The kernel's record of one calibration, shared by every plugin that bound it
/// (Kernel::bindCalibration): the variable estimating it and the plugin that registered it, or
/// none (the plugins that use it take their fixed value).
struct CalibrationSlot {
  VariableConstPtr variable;
  std::string owner;  ///< the registering plugin's instance name ("" when none)
};

/// How a plugin means to use a calibration (Kernel::bindCalibration).
struct CalibrationUse {
  std::string type_name;                        ///< the variable type it reads, e.g. "RotationVar"
  std::function<bool(const Variable&)> accepts;  ///< true for a variable of that type
  bool required = false;                        ///< no plugin registers it: an error at start
  std::string expected_owner;                   ///< for the error: who is expected to register it
};

/// A typed, read-only reference to a calibration another plugin estimates, resolved once at bind
/// time (Plugin::bind).  Empty (estimated() false) when no plugin estimates it: the user takes its
/// fixed value (the config's or meta.yaml's).  A calibration registered later (dvl_velocity's
/// searched time offset, registered at the initialization) reaches the reference through the
/// kernel's slot, its type checked when it is registered.
template <class T>
class CalibrationRef {
 public:
  CalibrationRef() = default;
  CalibrationRef(CalibrationKey key, std::shared_ptr<const CalibrationSlot> slot)
      : key_(std::move(key)), slot_(std::move(slot)) {}
  /// True when a plugin estimates it.
  bool estimated() const { return slot_ && slot_->variable; }
  explicit operator bool() const { return estimated(); }
  /// The variable (estimated() must be true); the kernel checked its type at bind/registration.
  const T& operator*() const { return static_cast<const T&>(*slot_->variable); }
  const T* operator->() const { return &**this; }
  /// The variable as a Linearization key (nullptr when not estimated).
  std::shared_ptr<const T> variable() const {
    return estimated() ? std::static_pointer_cast<const T>(slot_->variable) : nullptr;
  }
  /// The instance that estimates it ("" when none).
  std::string owner() const { return slot_ ? slot_->owner : std::string(); }
  const CalibrationKey& key() const { return key_; }

 private:
  CalibrationKey key_;
  std::shared_ptr<const CalibrationSlot> slot_;
};

/// Options of one EKF update (Kernel::update).  Negative values take the kernel's configured defaults
/// (config `filter.chi2_percentile`, `filter.chi2_multiplier`).
struct UpdateOptions {
  bool gate = true;
  double chi2_percentile = -1.0;  ///< e.g. 0.95
  double chi2_multiplier = -1.0;  ///< threshold = multiplier * quantile
  std::string who;                ///< for statistics and log lines
  /// A sensor's measurement (true) or a hypothesis the plugin makes about the motion (false: a
  /// zero-velocity pseudo-measurement).  The kernel's gate recovery (docs/reliability.md) acts
  /// only on measurements: a rejected hypothesis means the hypothesis is wrong, not the state.
  bool measurement = true;
};

struct UpdateResult {
  bool accepted = false;
  double chi2 = 0.0;       ///< r^T S^-1 r
  double threshold = 0.0;  ///< gate value it was compared with
};

/// What an update would do, without doing it (Kernel::previewUpdate).  Keep one per update kind
/// and reuse it: after the first preview, a preview of the same size does not allocate.
class UpdatePreview {
 public:
  /// False when the innovation covariance is not positive definite (the update would throw).
  bool ok() const { return step_.ok(); }
  /// r^T S⁻¹ r, what the kernel's gate would compare with its threshold.
  double chi2() const { return step_.chi2(); }
  /// The correction δx = K r over the whole state (state().dim(), blocks at Variable::index()):
  /// the update would move the estimate to x ⊞ δx.
  const Eigen::VectorXd& dx() const { return dx_; }
  /// δx's block of `v` (v in the state).
  Eigen::VectorXd::ConstSegmentReturnType of(const Variable& v) const { return dx_.segment(v.index(), v.size()); }
  /// δx on `vars`, stacked in that order (Linearization::variables() gives H's column order).
  void on(const std::vector<VariableConstPtr>& vars, Eigen::VectorXd& out) const {
    Eigen::Index size = 0;
    for (const auto& v : vars) size += v->size();
    out.resize(size);
    Eigen::Index off = 0;
    for (const auto& v : vars) {
      out.segment(off, v->size()) = of(*v);
      off += v->size();
    }
  }
  /// The posterior covariance P − K S Kᵀ, when the preview was asked for it (else empty).
  const Eigen::MatrixXd& covariance() const { return P_; }
  /// The algebra behind it: P Hᵀ, S, the whitened innovation (dvio/kalman_step.hpp).
  const KalmanStep& step() const { return step_; }

 private:
  friend class Kernel;
  KalmanStep step_;
  Eigen::VectorXd dx_;
  Eigen::MatrixXd P_;
};

/// IMU reading (raw, not bias-corrected), linearly interpolated.  The kernel keeps a bounded window
/// of IMU samples (the last minute before the state time and what it has read ahead), so ask for
/// times near the state time.
struct ImuReading {
  double t = 0.0;
  Vec3 w = Vec3::Zero();
  Vec3 a = Vec3::Zero();
};

class DVIO_VISIBLE Kernel {
 public:
  virtual ~Kernel() = default;

  // ---- read access
  virtual const State& state() const = 0;
  virtual const DatasetMeta& meta() const = 0;
  /// The state the initializer produced (nullptr before initialization).
  virtual const InitialState* initialState() const = 0;
  virtual double gravity() const = 0;  ///< magnitude, m/s^2; gravity is -gravity() * e_z in G
  virtual Logger& logger() = 0;
  virtual ImuReading imuAt(double t) const = 0;

  // ---- configuration services (Plugin::configure)
  virtual void subscribe(Plugin& who, const std::string& type) = 0;
  virtual void registerReader(const MeasurementReader& reader) = 0;

  // ---- state services
  /// Adds a variable (e.g. a calibration) with prior covariance P0 and no correlation.  The kernel
  /// owns it from here: the plugin keeps a read-only handle (std::shared_ptr<const T>).
  virtual void registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0) = 0;
  /// The same for a calibration other plugins may use, under what it is (CalibrationKey), in
  /// configure().  A key registered twice is a configuration error naming both plugins.
  virtual void registerCalibration(const Plugin& who, const CalibrationKey& key, const VariablePtr& v,
                                   const Eigen::MatrixXd& P0) = 0;

  // ---- binding services (Plugin::bind)
  /// The slot of calibration `key` for `who` (bindCalibration / requireCalibration below): throws
  /// InputError naming both plugins and the key when the registered variable is not of the type
  /// `use` accepts, or when `use.required` and no plugin registers it.
  virtual std::shared_ptr<const CalibrationSlot> bindCalibrationSlot(const Plugin& who, const CalibrationKey& key,
                                                                    const CalibrationUse& use) = 0;
  /// The calibration `key` as a T, when a plugin estimates it (else an empty reference: use the
  /// fixed value).  A variable of another type is an error at start naming both plugins.
  template <class T>
  CalibrationRef<T> bindCalibration(const Plugin& who, const CalibrationKey& key) {
    return CalibrationRef<T>(key, bindCalibrationSlot(who, key, use<T>(false, "")));
  }
  /// The same for a calibration `who` cannot do without: none registered is an error at start
  /// naming `who`, `expected_owner` (the plugin expected to estimate it) and the key.
  template <class T>
  CalibrationRef<T> requireCalibration(const Plugin& who, const CalibrationKey& key, const std::string& expected_owner) {
    return CalibrationRef<T>(key, bindCalibrationSlot(who, key, use<T>(true, expected_owner)));
  }

  /// EKF update with a chi-square gate of the linearized measurement (H bound to its variables).
  virtual UpdateResult update(const Linearization& lin, const UpdateOptions& options = {}) = 0;
  /// The update `lin` would make, without making it: the correction δx = K r and, with
  /// `covariance`, the posterior covariance, by the update's own arithmetic (dvio/kalman_step.hpp)
  /// at the current state and covariance, which it leaves untouched.  It is the update as applied
  /// when it passes the gate (the gate's chi-square is out.chi2(); the gate recovery of
  /// docs/reliability.md is not previewed).  An iterated update previews its iterates this way
  /// (plugins/visual_msckf).  Throws Error when a bound variable is not in the state.
  void previewUpdate(const Linearization& lin, UpdatePreview& out, bool covariance = false) const {
    for (const auto& v : lin.variables())
      if (!v->inState())
        throw Error("previewUpdate: variable '" + v->name() + "' is not in the state");
    const Eigen::MatrixXd& P = state().covariance();
    out.dx_.setZero(P.rows());
    out.P_.resize(0, 0);
    if (!out.step_.compute(P, lin.variables(), lin.H(), lin.r(), lin.R())) return;
    out.step_.correction(out.dx_);
    if (covariance) {
      out.P_ = P;
      out.step_.updateCovariance(out.P_);
    }
  }
  /// The same, returning a new preview (allocates; keep an UpdatePreview in a hot path).
  UpdatePreview previewUpdate(const Linearization& lin, bool covariance = false) const {
    UpdatePreview out;
    previewUpdate(lin, out, covariance);
    return out;
  }
  /// The clone window (paper §III.F; the kernel keeps it, as OpenVINS's StateHelper): the clone
  /// policy (the clone-policy plugin, else a sliding window of `max_clones`) decides whether the
  /// pose at state().time becomes a clone; the kernel clones it.  Returns the clone, or nullptr.
  virtual PoseVarConstPtr offerFrame(const FrameSummary& frame, int max_clones) = 0;
  /// While the window is over the policy's capacity: the kernel asks the policy which clone leaves
  /// and with which clones' measurements, calls `update(plan, leaving)` so that the caller can
  /// update with the features it saw there, then marginalizes the clone.  Returns how many left.
  virtual int shrinkWindow(const std::function<void(const MarginalizationPlan& plan, const PoseVar& leaving)>& update) = 0;
  /// Clones the current IMU pose (state().time) into the window (stochastic cloning).
  virtual PoseVarConstPtr cloneCurrent() = 0;
  /// Removes a variable (a clone, usually) and its covariance rows/columns.
  virtual void marginalize(const VariableConstPtr& v) = 0;

  // ---- roles of other plugins, reached through the kernel
  virtual ClonePolicy* clonePolicy() = 0;  ///< nullptr: the caller's default applies
  virtual const std::vector<FeatureRefiner*>& featureRefiners() const = 0;

  /// Adds a figure to the run summary ("<instance>.<key>"), printed at the end and in --json.
  virtual void report(const std::string& who, const std::string& key, double value) = 0;

  // ---- the run summary's setup and warnings, and a variable's prior reset
  /// A line of the run summary's setup, as the kernel prints each IMU figure and its source:
  /// "sigma = [0.02, 0.02, 0.02] m/s (dataset meta.yaml:27 noise.dvl_velocity_sigma)".
  virtual void setupNote(const Plugin& who, const std::string& line) = 0;
  /// A finding that makes the run end "ok, with warnings" (and fail under --strict): a doubtful
  /// alignment, a calibration at the edge of its search ...
  virtual void summaryWarning(const Plugin& who, const std::string& message) = 0;
  /// Replaces the value and prior of a registered variable: its value and first estimate become
  /// `value` (in valueVector()'s form: a rotation as quaternion xyzw), its covariance rows and
  /// columns are cleared and its block set to P0 (an initializer's estimate of a calibration the
  /// plugin registered at configure time, InitialState::references).
  virtual void resetPrior(const VariableConstPtr& v, const Eigen::VectorXd& value, const Eigen::MatrixXd& P0) = 0;

 private:
  template <class T>
  static CalibrationUse use(bool required, const std::string& expected_owner) {
    CalibrationUse u;
    u.type_name = T::staticTypeName();
    u.accepts = [](const Variable& v) { return dynamic_cast<const T*>(&v) != nullptr; };
    u.required = required;
    u.expected_owner = expected_owner;
    return u;
  }
};

}  // namespace dvio
