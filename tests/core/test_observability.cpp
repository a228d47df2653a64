// The unobservable directions and the observability-constrained Jacobian (dvio/observability.hpp).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

#include "dvio/observability.hpp"
#include "dvio/runtime/filter_core.hpp"

namespace {

using namespace dvio;

Vec3 randomVec(std::mt19937& rng, double s) {
  std::normal_distribution<double> n(0.0, s);
  const double x = n(rng), y = n(rng), z = n(rng);
  return Vec3(x, y, z);
}

Quat randomQuat(std::mt19937& rng) { return Quat(expSO3(randomVec(rng, 1.0))).normalized(); }

// A filter with IMU state, three clones and a calibration variable; the first estimates of the IMU
// and of the clones differ from their current values (as after updates with filter.fej: true).
struct WindowSetup {
  std::vector<ImuSample> imu;
  // Large noise: the clones and the IMU pose are then well apart in P (P⁻¹ well conditioned).
  FilterCore f{ImuNoise{1e-2, 1e-1, 1e-3, 1e-2}, 9.80733, [] {
                 FilterOptions o;
                 o.fej = true;
                 return o;
               }()};
  std::vector<PoseVarConstPtr> clones;
  std::shared_ptr<Vec3Var> calib = std::make_shared<Vec3Var>("calib.p");

  explicit WindowSetup(std::mt19937& rng) {
    for (int i = 0; i <= 100; ++i) imu.push_back({i * 0.01, Vec3(0.01, -0.02, 0.05), Vec3(0.1, 0.0, 9.80733)});
    f.setImu(&imu);
    Eigen::Matrix<double, 15, 15> P0 = Eigen::Matrix<double, 15, 15>::Identity();
    P0.diagonal() << Vec3::Constant(1e-3), Vec3::Constant(1e-2), Vec3::Constant(1e-2), Vec3::Constant(1e-6),
        Vec3::Constant(1e-4);
    f.initialize(0.0, randomQuat(rng), randomVec(rng, 20.0), randomVec(rng, 0.5), Vec3::Zero(), Vec3::Zero(), P0);
    f.registerVariable(calib, 1e-4 * Eigen::Matrix3d::Identity());
    for (int k = 1; k <= 3; ++k) {
      f.propagateTo(0.2 * k);
      clones.push_back(f.cloneCurrent());
    }
    f.propagateTo(0.75);
    // Move every current value away from its first estimate (what updates do with FEJ).
    State& s = const_cast<State&>(f.state());
    Eigen::VectorXd dx = Eigen::VectorXd::Zero(s.dim());
    for (int i = 0; i < s.dim(); ++i) dx(i) = std::normal_distribution<double>(0.0, 0.01)(rng);
    s.boxplus(dvio::kernelAccessForTests(), dx);
  }
  const State& state() const { return f.state(); }
  std::vector<VariableConstPtr> vars() const {
    const State& s = state();
    std::vector<VariableConstPtr> v = {s.imu.q, s.imu.p, s.imu.v, s.imu.bg, s.imu.ba};
    for (const auto& c : clones) v.push_back(c);
    v.push_back(calib);
    return v;
  }
};

// The columns of N are the error of the state moved by a global yaw α (or translation t) at its
// first estimates, as finite differences through the variables' own error definitions.
TEST(UnobservableDirections, AreTheFiniteDifferencesOfAGlobalYawAndTranslation) {
  std::mt19937 rng(3);
  WindowSetup su(rng);
  const State& s = su.state();
  const auto vars = su.vars();
  const Eigen::MatrixXd N = unobservableDirections(s, vars);
  ASSERT_EQ(N.rows(), 15 + 3 * 6 + 3);
  ASSERT_EQ(N.cols(), 4);

  const double a = 1e-6;
  const Mat3 Rz = Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
  Eigen::MatrixXd Nfd = Eigen::MatrixXd::Zero(N.rows(), 4);
  // IMU: R' = Rz R, so R ⊟ R' = Log(Rᵀ Rz R); p' = Rz p + t; v' = Rz v.
  const Mat3 R = s.imu.q->fejR();
  Nfd.block<3, 1>(0, 0) = logSO3(R.transpose() * Rz * R) / a;
  Nfd.block<3, 1>(3, 0) = (Rz * s.imu.p->fej() - s.imu.p->fej()) / a;
  Nfd.block<3, 1>(6, 0) = (Rz * s.imu.v->fej() - s.imu.v->fej()) / a;
  for (int k = 0; k < 3; ++k) Nfd.block<3, 1>(3, 1 + k) = Vec3::Unit(k);
  for (size_t i = 0; i < su.clones.size(); ++i) {
    const int c = 15 + 6 * static_cast<int>(i);
    const Mat3 Rc = su.clones[i]->fejR_ItoG();
    Nfd.block<3, 1>(c, 0) = logSO3(Rc.transpose() * Rz * Rc) / a;
    Nfd.block<3, 1>(c + 3, 0) = (Rz * su.clones[i]->fejP() - su.clones[i]->fejP()) / a;
    for (int k = 0; k < 3; ++k) Nfd.block<3, 1>(c + 3, 1 + k) = Vec3::Unit(k);
  }
  EXPECT_LT((N - Nfd).cwiseAbs().maxCoeff(), 1e-4 * (1.0 + N.cwiseAbs().maxCoeff())) << N << "\n\n" << Nfd;
  // At the first estimates, not at the current values (which differ here).
  EXPECT_GT((N.block<3, 1>(15, 0) - su.clones[0]->R_ItoG().transpose() * Vec3::UnitZ()).norm(), 1e-4);
  // Biases and the calibration variable are fixed to the body.
  EXPECT_EQ(N.middleRows(9, 6).norm(), 0.0);
  EXPECT_EQ(N.bottomRows(3).norm(), 0.0);
}

// The constrained H is the closest one (Frobenius) with H N = 0: it annihilates N and differs from
// H only within the row space spanned by Nᵀ.
TEST(ConstrainToUnobservable, IsTheClosestJacobianThatAnnihilatesN) {
  std::mt19937 rng(5);
  WindowSetup su(rng);
  const Eigen::MatrixXd N = unobservableDirections(su.state(), su.vars());
  Eigen::MatrixXd H(7, N.rows());
  for (int i = 0; i < H.size(); ++i) H(i) = std::normal_distribution<double>()(rng);
  Eigen::MatrixXd Hc = H;
  constrainToUnobservable(Hc, N);
  EXPECT_GT((H * N).norm(), 1.0);
  EXPECT_LT((Hc * N).norm(), 1e-10 * H.norm() * N.norm());
  // H − Hc = H N (NᵀN)⁻¹ Nᵀ: its rows lie in span(Nᵀ), i.e. (H − Hc) (I − N (NᵀN)⁻¹ Nᵀ) = 0.
  const Eigen::MatrixXd Pi =
      Eigen::MatrixXd::Identity(N.rows(), N.rows()) - N * (N.transpose() * N).ldlt().solve(N.transpose());
  EXPECT_LT(((H - Hc) * Pi).norm(), 1e-10 * H.norm());
  // Any other H' with H' N = 0 is farther from H.
  for (int k = 0; k < 10; ++k) {
    Eigen::MatrixXd D(7, N.rows());
    for (int i = 0; i < D.size(); ++i) D(i) = std::normal_distribution<double>(0.0, 0.01)(rng);
    const Eigen::MatrixXd Hother = Hc + D * Pi;
    EXPECT_LT((Hother * N).norm(), 1e-9 * H.norm() * N.norm());
    EXPECT_GT((Hother - H).norm(), (Hc - H).norm());
  }
  // Nothing to do without IMU pose or clones in the update.
  Eigen::MatrixXd Hb(2, 3);
  Hb << 1, 2, 3, 4, 5, 6;
  const Eigen::MatrixXd Hb0 = Hb;
  constrainToUnobservable(Hb, Eigen::MatrixXd::Zero(3, 4));
  EXPECT_EQ(Hb, Hb0);
}

// Through the production update (FilterCore::update): a constrained Jacobian adds no information
// along the unobservable directions at the first estimates, Nᵀ P⁺⁻¹ N = Nᵀ P⁻¹ N; the raw one does.
TEST(ConstrainToUnobservable, TheUpdateGainsNoInformationAlongTheUnobservableDirections) {
  for (const bool constrained : {true, false}) {
    std::mt19937 rng(11);
    WindowSetup su(rng);
    const State& s = su.state();
    Linearization lin(6);
    Eigen::MatrixXd Hq(6, 3), Hp(6, 3), Hc0(6, 6), Hc1(6, 6);
    for (auto* M : {&Hq, &Hp, &Hc0, &Hc1})
      for (int i = 0; i < M->size(); ++i) (*M)(i) = std::normal_distribution<double>()(rng);
    lin.add(s.imu.q, Hq);
    lin.add(s.imu.p, Hp);
    lin.add(su.clones[0], Hc0);
    lin.add(su.clones[2], Hc1);
    lin.residual().setZero();
    lin.noise() = 0.01 * Eigen::MatrixXd::Identity(6, 6);
    if (constrained) constrainToUnobservable(lin, s);
    const Eigen::MatrixXd Nfull = unobservableDirections(s, s.variables());
    const auto info = [&] {
      const Eigen::MatrixXd& P = s.covariance();
      return Eigen::MatrixXd(Nfull.transpose() * P.ldlt().solve(Nfull));
    };
    const Eigen::MatrixXd I0 = info();
    UpdateOptions uo;
    uo.gate = false;
    ASSERT_TRUE(su.f.update(lin.variables(), lin.H(), lin.r(), lin.R(), uo).accepted);
    const Eigen::MatrixXd I1 = info();
    if (constrained)
      EXPECT_LT((I1 - I0).norm(), 1e-6 * I0.norm()) << I0 << "\n\n" << I1;
    else
      EXPECT_GT((I1 - I0).norm(), 1e-3 * I0.norm());
  }
}

}  // namespace
