#include "dvio/runtime/filter_core.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "dvio/error.hpp"

namespace dvio {

FilterCore::FilterCore(const ImuNoise& noise, double gravity, const FilterOptions& opt)
    : prop_(noise, gravity), opt_(opt) {
  setFirstEstimateJacobians(opt_.fej);
}

void FilterCore::setFirstEstimateJacobians(bool on) {
  opt_.fej = on;
  prop_.setFirstEstimateJacobians(on);
  // With FEJ the IMU orientation, position and velocity keep their first estimate between
  // propagations (variable.hpp); its biases follow the current value.
  state_.imu.q->setKeepsFirstEstimate(key_, on);
  state_.imu.p->setKeepsFirstEstimate(key_, on);
  state_.imu.v->setKeepsFirstEstimate(key_, on);
  for (const auto& [t, c] : state_.mutableClones(key_)) c->setKeepsFirstEstimate(key_, on);
}

void FilterCore::resetImuFirstEstimates() {
  state_.imu.q->resetFirstEstimate(key_);
  state_.imu.p->resetFirstEstimate(key_);
  state_.imu.v->resetFirstEstimate(key_);
  state_.imu.bg->resetFirstEstimate(key_);
  state_.imu.ba->resetFirstEstimate(key_);
}

void FilterCore::initialize(double t, const Quat& q, const Vec3& p, const Vec3& v, const Vec3& bg, const Vec3& ba,
                            const Eigen::Matrix<double, 15, 15>& P0) {
  state_.time = t;
  state_.imu.q->setQuat(key_, q);
  state_.imu.p->setValue(key_, p);
  state_.imu.v->setValue(key_, v);
  state_.imu.bg->setValue(key_, bg);
  state_.imu.ba->setValue(key_, ba);
  state_.mutableCovariance(key_).topLeftCorner<15, 15>() = P0;
  for (const VariablePtr& var : state_.mutableVariables(key_)) var->resetFirstEstimate(key_);
  if (imu_) {
    imu_->fill(t);
    cursor_ = 0;
    ImuPropagator::interpolate(imu_->samples(), t, cursor_);
  }
}

void FilterCore::propagateTo(double t) {
  if (!imu_ || t <= state_.time) return;
  // The window holds every sample from before state.time to the first at or after t, so the
  // propagation is the same as over the whole recording.
  imu_->fill(t);
  if (!(prop_.gapModel().nominal_period > 0.0) && imu_->samples().size() >= 3) {
    // The nominal period from the first intervals (the gap report's rule, imu_guard.cpp).
    ImuGapModel m = prop_.gapModel();
    m.nominal_period = ImuPropagator::nominalPeriod(imu_->samples());
    prop_.setGapModel(m);
  }
  imu_gap_time_ += prop_.propagate(state_, imu_->samples(), t, cursor_);
  // The propagated estimate is the IMU's first estimate at t: the updates at t linearize there.
  resetImuFirstEstimates();
  const size_t gone = imu_->release(state_.time);
  cursor_ -= std::min(cursor_, gone);
}

UpdateResult FilterCore::update(const std::vector<VariableConstPtr>& vars, const Eigen::Ref<const Eigen::MatrixXd>& H,
                                const Eigen::Ref<const Eigen::VectorXd>& r, const Eigen::Ref<const Eigen::MatrixXd>& R,
                                const UpdateOptions& o) {
  const std::string who = o.who.empty() ? std::string("update") : o.who;
  int cols = 0;
  for (const auto& v : vars) {
    if (!v || !v->inState())
      throw Error(fmt::format("{}: update names a variable that is not in the state ('{}').", who, v ? v->name() : "null"));
    cols += v->size();
  }
  const int m = static_cast<int>(r.size());
  if (H.rows() != m || H.cols() != cols || R.rows() != m || R.cols() != m)
    throw Error(fmt::format("{}: update sizes disagree (H {}x{}, r {}, R {}x{}, variables {} columns).", who, H.rows(),
                            H.cols(), m, R.rows(), R.cols(), cols));
  UpdateResult res;
  if (m == 0) return res;
  if (!H.allFinite() || !r.allFinite() || !R.allFinite())
    throw RunError(state_.time, fmt::format("{} produced a non-finite Jacobian, residual or noise", who));

  const int n = state_.dim();
  // One factorization of S per update (dvio/kalman_step.hpp): the gate, the whiteness statistic
  // and the gain all use it.
  KalmanStep& ks = step_;
  if (!ks.compute(state_.covariance(), vars, H, r, R))
    throw RunError(state_.time, fmt::format("{}: innovation covariance is not positive definite", who));
  res.chi2 = ks.chi2();
  auto& st = stats_[who];
  st.addNis(state_.time, res.chi2, m);
  if (ks.cholesky()) {
    // Whiteness: w = L⁻¹ r of this update against the previous one of the same size.
    const Eigen::VectorXd& w = ks.whitened();
    if (st.prev_white.size() == w.size()) {
      st.lag1_sum += w.dot(st.prev_white);
      st.lag0_sum += 0.5 * (w.squaredNorm() + st.prev_white.squaredNorm());
      ++st.lag_pairs;
    }
    st.prev_white = w;
  }
  if (o.gate) {
    const double pct = o.chi2_percentile > 0 ? o.chi2_percentile : opt_.chi2_percentile;
    const double mul = o.chi2_multiplier > 0 ? o.chi2_multiplier : opt_.chi2_multiplier;
    res.threshold = mul * chi2_.quantile(m, pct);
    if (!(res.chi2 <= res.threshold)) {
      ++st.rejected;
      if (st.reject_run++ == 0) st.reject_run_start = state_.time;
      if (!o.measurement || !recoverFromRejections(vars, H, r, R, res, st, who)) return res;
      // The recovery inflated P: a new S, factored once in its turn.
      if (!ks.compute(state_.covariance(), vars, H, r, R))
        throw RunError(state_.time, fmt::format("{}: innovation covariance is not positive definite", who));
    }
  }
  st.reject_run = 0;
  // K = P Hᵀ S⁻¹; x ← x ⊞ K r; P ← P − K S Kᵀ (= P − K (P Hᵀ)ᵀ), kept symmetric.
  dx_.resize(n);
  ks.correction(dx_);
  Eigen::MatrixXd& Pm = state_.mutableCovariance(key_);
  ks.updateCovariance(Pm);
  for (int i = 0; i < n; ++i)
    if (!(Pm(i, i) >= 0.0) || !std::isfinite(Pm(i, i)))
      throw RunError(state_.time, fmt::format("covariance diagonal {} became {} after the update from {}", i,
                                              Pm(i, i), who));
  state_.boxplus(key_, dx_);
  // Variables that do not keep a first estimate (all of them with filter.fej: false; calibration
  // and biases with FEJ) are linearized at their new value from now on.
  for (const VariablePtr& var : state_.mutableVariables(key_))
    if (!var->keepsFirstEstimate()) var->resetFirstEstimate(key_);
  res.accepted = true;
  ++st.accepted;
  st.chi2_sum += res.chi2;
  st.dof_sum += m;
  return res;
}

// ---- Gate recovery (docs/reliability.md): the way out of the gating death spiral.
//
// A sensor whose every update the gate rejects, for recovery_time seconds and at least
// kMinRecoveryUpdates updates in a row, while its data pass the plugin's own plausibility checks,
// is more likely right than a state that has drifted with a covariance too small to admit it: a
// real sensor fails by outliers (some rejections among acceptances) or by flagging its data
// invalid, not by agreeing with itself against a confident filter for many seconds.  The kernel
// then concludes that the state is wrong and inflates the covariance of what this update
// observes (the variables of its Linearization) by a congruence P ← D P D, D = √k on those
// variables and 1 elsewhere: correlations are kept, P stays positive semi-definite, and the
// innovation covariance becomes S(k) = R + k H P Hᵀ, so k is the smallest power of two that
// brings the chi-square below half the gate.  The update is then applied (ungated).
namespace {
constexpr long kMinRecoveryUpdates = 3;
constexpr double kMaxRecoveryFactor = 1e8;
constexpr double kEscalationRuns = 6.0;
constexpr double kCoInflation = 4.0;
}  // namespace

double FilterCore::recoveryFactor(const std::vector<Eigen::MatrixXd>& blocks,
                                  const std::vector<bool>& inflate, const Eigen::MatrixXd& R, const Eigen::VectorXd& r,
                                  double threshold, double* chi2_after) {
  // S(k) = R + Σ_ab c_a c_b H_a P_ab H_bᵀ with c = √k on the inflated variables, 1 elsewhere.
  const std::size_t nv = inflate.size();
  for (double k = 2.0; k <= kMaxRecoveryFactor; k *= 2.0) {
    Eigen::MatrixXd S = R;
    for (std::size_t a = 0; a < nv; ++a)
      for (std::size_t b = 0; b < nv; ++b)
        S += (inflate[a] ? std::sqrt(k) : 1.0) * (inflate[b] ? std::sqrt(k) : 1.0) * blocks[a * nv + b];
    const Eigen::LDLT<Eigen::MatrixXd> l(S);
    if (l.info() != Eigen::Success || !l.isPositive()) continue;
    const double c = r.dot(l.solve(r));
    if (c <= 0.5 * threshold) {
      if (chi2_after) *chi2_after = c;
      return k;
    }
  }
  return 0.0;
}

bool FilterCore::recoverFromRejections(const std::vector<VariableConstPtr>& vars, const Eigen::Ref<const Eigen::MatrixXd>& H,
                                       const Eigen::Ref<const Eigen::VectorXd>& r,
                                       const Eigen::Ref<const Eigen::MatrixXd>& R, const UpdateResult& res,
                                       UpdateStats& st, const std::string& who) {
  if (!(opt_.recovery_time > 0.0) || st.reject_run < kMinRecoveryUpdates ||
      state_.time - st.reject_run_start < opt_.recovery_time)
    return false;
  Recovery ev;
  ev.who = who;
  ev.t = state_.time;
  ev.chi2 = res.chi2;
  ev.threshold = res.threshold;
  ev.rejected_for = state_.time - st.reject_run_start;
  ev.rejected_updates = st.reject_run;
  // H_a P_ab H_bᵀ for every pair of the update's variables (the update's own sparsity).
  const Eigen::MatrixXd& P = state_.covariance();
  const std::size_t nv = vars.size();
  std::vector<Eigen::MatrixXd> blocks(nv * nv);
  std::vector<int> offs(nv, 0);
  for (std::size_t a = 1; a < nv; ++a) offs[a] = offs[a - 1] + vars[a - 1]->size();
  for (std::size_t a = 0; a < nv; ++a)
    for (std::size_t b = 0; b < nv; ++b)
      blocks[a * nv + b] = H.middleCols(offs[a], vars[a]->size()) *
                           P.block(vars[a]->index(), vars[b]->index(), vars[a]->size(), vars[b]->size()) *
                           H.middleCols(offs[b], vars[b]->size()).transpose();
  // Which variables are wrong: each one alone, then all of them; the set that admits the residual
  // with the smallest inflation is the likeliest (a velocity knocked off by a shock needs only the
  // velocity's covariance, not the attitude's, and inflating the attitude too would let the update
  // turn the vehicle to explain it).
  std::vector<bool> best_set;
  double best_k = 0.0, best_chi2 = 0.0;
  auto consider = [&](const std::vector<bool>& set) {
    double c = 0.0;
    const double k = recoveryFactor(blocks, set, R, r, res.threshold, &c);
    if (k > 0.0 && (best_k == 0.0 || k < best_k)) {
      best_k = k;
      best_chi2 = c;
      best_set = set;
    }
  };
  // A recovery that did not hold (the same sensor rejected again for a whole run within
  // kEscalationRuns recovery times) inflated too little: then everything the sensor observes.
  const bool escalate = st.recoveries > 0 && state_.time - st.last_recovery_t < kEscalationRuns * opt_.recovery_time;
  if (!escalate)
    for (std::size_t a = 0; a < nv; ++a) {
      std::vector<bool> one(nv, false);
      one[a] = true;
      consider(one);
    }
  consider(std::vector<bool>(nv, true));
  ev.factor = best_k;
  ev.chi2_after = best_chi2;
  for (std::size_t a = 0; a < nv; ++a)
    if (best_set.empty() || best_set[a]) ev.variables += (ev.variables.empty() ? "" : ", ") + vars[a]->name();
  if (!(ev.factor > 0.0)) {
    // Nothing this sensor observes can explain the residual: leave the state alone and try again
    // at the next rejection (the run keeps counting).
    ev.failed = true;
    if (on_recovery_) on_recovery_(ev);
    return false;
  }
  Eigen::VectorXd d = Eigen::VectorXd::Ones(state_.dim());
  // The set that admits the residual gets k; the rest of what the sensor observes is doubted too
  // (the state was wrong, and one update's residual does not show an attitude or bias error that
  // only grows over the next seconds), by at most kCoInflation.
  for (std::size_t a = 0; a < nv; ++a)
    d.segment(vars[a]->index(), vars[a]->size())
        .setConstant(std::sqrt(best_set[a] ? ev.factor : std::min(ev.factor, kCoInflation)));
  Eigen::MatrixXd& Pm = state_.mutableCovariance(key_);
  Pm = d.asDiagonal() * Pm * d.asDiagonal();
  ++st.recoveries;
  st.last_recovery_t = state_.time;
  st.reject_run = 0;
  if (on_recovery_) on_recovery_(ev);
  return true;
}

void FilterCore::resetPrior(const VariableConstPtr& cv, const Eigen::VectorXd& value, const Eigen::MatrixXd& P0) {
  const VariablePtr v = cv ? state_.mutableVariable(key_, *cv) : nullptr;
  if (!v || !v->inState()) throw Error("resetPrior: the variable is not in the state");
  if (P0.rows() != v->size() || P0.cols() != v->size())
    throw Error(fmt::format("variable '{}': a {}x{} prior for size {}", v->name(), P0.rows(), P0.cols(), v->size()));
  if (value.size() != v->valueVector().size())
    throw Error(fmt::format("variable '{}': a value of {} numbers for a value of {}", v->name(), value.size(),
                            v->valueVector().size()));
  v->setValueVector(key_, value);
  Eigen::MatrixXd& P = state_.mutableCovariance(key_);
  P.middleRows(v->index(), v->size()).setZero();
  P.middleCols(v->index(), v->size()).setZero();
  P.block(v->index(), v->index(), v->size(), v->size()) = P0;
  v->resetFirstEstimate(key_);
}

PoseVarConstPtr FilterCore::cloneCurrent() {
  if (state_.clone(state_.time)) return state_.clone(state_.time);
  auto c = std::make_shared<PoseVar>(fmt::format("clone.{}", clone_counter_++), state_.time, state_.imu.q->quat(),
                                     state_.imu.p->value());
  // The clone equals the IMU pose [θ, p] (rows 0..5): its covariance rows copy those rows.
  const int n = state_.dim();
  const Eigen::MatrixXd& P = state_.covariance();
  Eigen::MatrixXd cross(n + 6, 6);
  cross.topRows(n) = P.leftCols(6);
  cross.bottomRows(6) = P.topLeftCorner(6, 6);
  // The clone's first estimate is the IMU's (FEJ): the propagated pose at the clone's time.
  c->setFirstEstimate(key_, state_.imu.q->fejQuat(), state_.imu.p->fej());
  c->setKeepsFirstEstimate(key_, opt_.fej);
  state_.addVariable(key_, c, cross);
  state_.insertClone(key_, c);
  return c;
}

PoseVarConstPtr FilterCore::offerFrame(ClonePolicy* policy, const FrameSummary& frame, int max_clones) {
  if (!policy) {
    sliding_window_.setMaxClones(max_clones);
    policy = &sliding_window_;
  }
  return policy->acceptFrame(frame, state_) ? cloneCurrent() : nullptr;
}

int FilterCore::shrinkWindow(ClonePolicy* policy,
                             const std::function<void(const MarginalizationPlan& plan, const PoseVar& leaving)>& update) {
  if (!policy) policy = &sliding_window_;
  int n = 0;
  while (policy->needsMarginalization(state_)) {
    if (++n > 1000) throw RunError(state_.time, "the clone policy never stops marginalizing (1000 clones in one frame)");
    const MarginalizationPlan plan = policy->planMarginalization(state_);
    const PoseVarConstPtr leaving = state_.clone(plan.remove_time);
    if (!leaving)
      throw RunError(state_.time, fmt::format("the clone policy asked to remove a clone at t = {:.6f} s that is not in "
                                              "the window",
                                              plan.remove_time));
    for (double t : plan.measurement_times)
      if (!state_.clone(t))
        throw RunError(state_.time, fmt::format("the clone policy's plan names measurements of a clone at t = {:.6f} s "
                                                "that is not in the window",
                                                t));
    if (update) update(plan, *leaving);
    marginalize(leaving);
  }
  return n;
}

void FilterCore::marginalize(const VariableConstPtr& v) {
  if (!v || !v->inState()) return;
  if (v == state_.imu.q || v == state_.imu.p || v == state_.imu.v || v == state_.imu.bg || v == state_.imu.ba)
    throw Error("the IMU state cannot be marginalized");
  state_.removeVariable(key_, *v);
}

void FilterCore::registerVariable(const VariablePtr& v, const Eigen::MatrixXd& P0) {
  if (P0.rows() != v->size() || P0.cols() != v->size())
    throw Error(fmt::format("variable '{}' registered with a {}x{} prior for size {}", v->name(), P0.rows(), P0.cols(),
                            v->size()));
  if (state_.calibrationVar(v->name()))
    throw Error(fmt::format("variable '{}' is registered twice", v->name()));
  const int n = state_.dim();
  Eigen::MatrixXd cross = Eigen::MatrixXd::Zero(n + v->size(), v->size());
  cross.bottomRows(v->size()) = P0;
  v->resetFirstEstimate(key_);
  state_.addVariable(key_, v, cross);
  state_.insertCalibration(key_, v);
}

void FilterCore::registerCalibration(const std::string& owner, const CalibrationKey& key, const VariablePtr& v,
                                     const Eigen::MatrixXd& P0) {
  CalibrationRole& role = calib_roles_[key];
  if (role.slot->variable)
    throw InputError(fmt::format("plugins '{}' and '{}' both estimate the {}; give one of them a frame of its own "
                                 "(its 'frame' parameter) or stop one estimating it.",
                                 role.slot->owner, owner, key.describe()));
  // A registration after bind (dvl_velocity's searched time offset) meets the plugins that bound
  // the key already: each of them must be able to read it as the type it asked for.
  for (const auto& [user, use] : role.uses)
    if (!use.accepts(*v)) throw calibrationTypeError(user, use, owner, *v, key);
  registerVariable(v, P0);
  role.slot->variable = v;
  role.slot->owner = owner;
}

std::shared_ptr<const CalibrationSlot> FilterCore::bindCalibration(const std::string& user, const CalibrationKey& key,
                                                                  const CalibrationUse& use) {
  CalibrationRole& role = calib_roles_[key];
  if (role.slot->variable && !use.accepts(*role.slot->variable))
    throw calibrationTypeError(user, use, role.slot->owner, *role.slot->variable, key);
  if (!role.slot->variable && use.required)
    throw InputError(fmt::format("plugin '{}' needs the {}, but no plugin estimates it{}.", user, key.describe(),
                                 use.expected_owner.empty()
                                     ? std::string()
                                     : fmt::format(" (it is '{}' that registers it, when configured to estimate it)",
                                                   use.expected_owner)));
  role.uses.emplace_back(user, use);
  return role.slot;
}

InputError FilterCore::calibrationTypeError(const std::string& user, const CalibrationUse& use, const std::string& owner,
                                            const Variable& v, const CalibrationKey& key) {
  return InputError(fmt::format("plugin '{}' uses the {} as a {}, but plugin '{}' registers it as a {} ('{}'); the two "
                                "plugins disagree on what it is.",
                                user, key.describe(), use.type_name, owner, v.typeName(), v.name()));
}

void FilterCore::checkHealth(const std::string& context) const {
  const auto& s = state_;
  const double t = s.time;
  if (!s.imu.q->quat().coeffs().allFinite() || !s.imu.p->value().allFinite() || !s.imu.v->value().allFinite() ||
      !s.imu.bg->value().allFinite() || !s.imu.ba->value().allFinite())
    throw RunError(t, fmt::format("the state became non-finite after {}", context));
  const double speed = s.imu.v->value().norm();
  if (speed > opt_.max_velocity)
    throw RunError(t, fmt::format("diverged: speed {:.2f} m/s exceeds filter.max_velocity {:.2f} m/s after {}", speed,
                                  opt_.max_velocity, context));
  const auto& P = s.covariance();
  for (int i = 0; i < s.dim(); ++i)
    if (!(P(i, i) >= 0.0) || !std::isfinite(P(i, i)))
      throw RunError(t, fmt::format("covariance diagonal {} is {} after {}", i, P(i, i), context));
  // The one divergence guard of a run (plugins have none of their own): the largest standard
  // deviation of the position along an axis.
  const double sp = std::sqrt(P.diagonal().segment<3>(s.imu.p->index()).maxCoeff());
  if (sp > opt_.max_position_sigma)
    throw RunError(t, fmt::format("diverged: position sigma {:.1f} m (largest axis) exceeds filter.max_position_sigma "
                                  "{:.1f} m after {}",
                                  sp, opt_.max_position_sigma, context));
}

}  // namespace dvio
