// Alignment against independent solutions: Horn's closed-form quaternion method (1987) for
// se3/sim3, a brute-force yaw search for posyaw, and local optimality of the returned transform.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "dvio/error.hpp"
#include "dvio/eval/alignment.hpp"
#include "eval_test_util.hpp"

namespace dvio::eval {
namespace {

using test::randomRotation;
using test::randomVector;

struct Points {
  std::vector<Vec3> est, gt;
};

// gt = s R est + t + noise, with est spread over a 3D box.
Points makePoints(std::mt19937& rng, std::size_t n, const Mat3& R, const Vec3& t, double s, double noise) {
  Points p;
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 x(u(rng), u(rng), 0.3 * u(rng));
    p.est.push_back(x);
    p.gt.push_back(s * R * x + t + randomVector(rng, noise));
  }
  return p;
}

// Horn (1987): the rotation maximizing Σ b_iᵀ R a_i is the unit quaternion of the largest
// eigenvalue of the symmetric 4x4 matrix N built from M = Σ a_i b_iᵀ.
struct HornResult {
  Mat3 R;
  Vec3 t;
  double s;
};
HornResult horn(const std::vector<Vec3>& est, const std::vector<Vec3>& gt, bool with_scale) {
  Vec3 ma = Vec3::Zero(), mb = Vec3::Zero();
  for (std::size_t i = 0; i < est.size(); ++i) {
    ma += est[i];
    mb += gt[i];
  }
  ma /= static_cast<double>(est.size());
  mb /= static_cast<double>(gt.size());
  Mat3 M = Mat3::Zero();
  double saa = 0.0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    M += (est[i] - ma) * (gt[i] - mb).transpose();
    saa += (est[i] - ma).squaredNorm();
  }
  const double Sxx = M(0, 0), Sxy = M(0, 1), Sxz = M(0, 2), Syx = M(1, 0), Syy = M(1, 1), Syz = M(1, 2), Szx = M(2, 0),
               Szy = M(2, 1), Szz = M(2, 2);
  Eigen::Matrix4d N;
  N << Sxx + Syy + Szz, Syz - Szy, Szx - Sxz, Sxy - Syx,  //
      Syz - Szy, Sxx - Syy - Szz, Sxy + Syx, Szx + Sxz,   //
      Szx - Sxz, Sxy + Syx, -Sxx + Syy - Szz, Syz + Szy,  //
      Sxy - Syx, Szx + Sxz, Syz + Szy, -Sxx - Syy + Szz;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(N);
  const Eigen::Vector4d q = es.eigenvectors().col(3);  // eigenvalues ascending
  HornResult h;
  h.R = Quat(q(0), q(1), q(2), q(3)).normalized().toRotationMatrix();
  double sab = 0.0;
  for (std::size_t i = 0; i < est.size(); ++i) sab += (gt[i] - mb).dot(h.R * (est[i] - ma));
  h.s = with_scale ? sab / saa : 1.0;  // least-squares scale of b ≈ s R a (Umeyama's criterion)
  h.t = mb - h.s * h.R * ma;
  return h;
}

double cost(const std::vector<Vec3>& est, const std::vector<Vec3>& gt, const Mat3& R, const Vec3& t, double s) {
  double c = 0.0;
  for (std::size_t i = 0; i < est.size(); ++i) c += (gt[i] - (s * R * est[i] + t)).squaredNorm();
  return c;
}

TEST(Alignment, UmeyamaRecoversAnExactRigidTransform) {
  std::mt19937 rng(1);
  const Mat3 R = randomRotation(rng);
  const Vec3 t(3.0, -2.0, 7.5);
  const Points p = makePoints(rng, 50, R, t, 1.0, 0.0);
  const Similarity T = alignUmeyama(p.est, p.gt, false);
  EXPECT_LT((T.R - R).norm(), 1e-10);
  EXPECT_LT((T.t - t).norm(), 1e-9);
  EXPECT_EQ(T.s, 1.0);
}

TEST(Alignment, UmeyamaSe3MatchesHornOnNoisyPoints) {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    const Points p = makePoints(rng, 200, randomRotation(rng), randomVector(rng, 20.0), 1.0, 0.3);
    const Similarity T = alignUmeyama(p.est, p.gt, false);
    const HornResult h = horn(p.est, p.gt, false);
    EXPECT_LT((T.R - h.R).norm(), 1e-9) << "trial " << trial;
    EXPECT_LT((T.t - h.t).norm(), 1e-8) << "trial " << trial;
    EXPECT_NEAR(T.R.determinant(), 1.0, 1e-12);
  }
}

TEST(Alignment, UmeyamaSim3MatchesHornAndRecoversScale) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const double s = 0.5 + 0.1 * trial;
    const Points p = makePoints(rng, 200, randomRotation(rng), randomVector(rng, 20.0), s, 0.2);
    const Similarity T = alignUmeyama(p.est, p.gt, true);
    const HornResult h = horn(p.est, p.gt, true);
    EXPECT_LT((T.R - h.R).norm(), 1e-9);
    EXPECT_NEAR(T.s, h.s, 1e-9);
    EXPECT_LT((T.t - h.t).norm(), 1e-8);
    EXPECT_NEAR(T.s, s, 5e-3 * s) << "noise of 0.2 m over ±10 m barely moves the scale";
  }
  // Noise-free: exact.
  const Mat3 R = randomRotation(rng);
  const Points p = makePoints(rng, 30, R, Vec3(1, 2, 3), 1.7, 0.0);
  const Similarity T = alignUmeyama(p.est, p.gt, true);
  EXPECT_NEAR(T.s, 1.7, 1e-12);
  EXPECT_LT((T.R - R).norm(), 1e-10);
}

TEST(Alignment, UmeyamaIsALocalMinimumOfTheCost) {
  std::mt19937 rng(4);
  const Points p = makePoints(rng, 100, randomRotation(rng), randomVector(rng, 5.0), 1.3, 0.5);
  for (bool with_scale : {false, true}) {
    const Similarity T = alignUmeyama(p.est, p.gt, with_scale);
    const double c0 = cost(p.est, p.gt, T.R, T.t, T.s);
    for (int k = 0; k < 200; ++k) {
      const Mat3 dR = expSO3(randomVector(rng, 1e-3));
      const Vec3 dt = randomVector(rng, 1e-3);
      const double ds = with_scale ? 1e-3 * std::normal_distribution<double>(0, 1)(rng) : 0.0;
      EXPECT_GE(cost(p.est, p.gt, dR * T.R, T.t + dt, T.s + ds), c0);
    }
  }
}

TEST(Alignment, UmeyamaNeverReturnsAReflection) {
  // The ground truth is the mirror image (y -> -y) of the estimate: U Vᵀ would be a reflection;
  // Umeyama's S = diag(1, 1, -1) must give the best proper rotation, which Horn's method finds too.
  std::mt19937 rng(5);
  std::vector<Vec3> est, gt;
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  for (int i = 0; i < 60; ++i) {
    const Vec3 x(u(rng), u(rng), u(rng));
    est.push_back(x);
    gt.push_back(Vec3(x.x(), -x.y(), x.z()));
  }
  const Similarity T = alignUmeyama(est, gt, false);
  EXPECT_NEAR(T.R.determinant(), 1.0, 1e-12);
  const HornResult h = horn(est, gt, false);
  EXPECT_NEAR(cost(est, gt, T.R, T.t, 1.0), cost(est, gt, h.R, h.t, 1.0), 1e-8);
}

TEST(Alignment, UmeyamaHandlesPlanarPoints) {
  // Points in a plane (rank-2 cross-covariance) still fix the rotation uniquely.
  std::mt19937 rng(6);
  const Mat3 R = randomRotation(rng);
  std::vector<Vec3> est, gt;
  for (int i = 0; i < 20; ++i) {
    const Vec3 x(std::cos(0.3 * i) * i, std::sin(0.3 * i), 0.0);
    est.push_back(x);
    gt.push_back(R * x + Vec3(1, 1, 1));
  }
  const Similarity T = alignUmeyama(est, gt, false);
  EXPECT_LT((T.R - R).norm(), 1e-9);
}

// Brute force: the yaw minimizing Σ |b - Rz(ψ) a|² (centred points) on a 0.1° grid (the cost is a
// sinusoid in ψ, so the grid minimum brackets the true one), then
// golden-section refinement.
double bruteForceYaw(const std::vector<Vec3>& est, const std::vector<Vec3>& gt) {
  Vec3 ma = Vec3::Zero(), mb = Vec3::Zero();
  for (std::size_t i = 0; i < est.size(); ++i) {
    ma += est[i];
    mb += gt[i];
  }
  ma /= static_cast<double>(est.size());
  mb /= static_cast<double>(est.size());
  auto f = [&](double psi) {
    const Mat3 Rz = Eigen::AngleAxisd(psi, Vec3::UnitZ()).toRotationMatrix();
    double c = 0.0;
    for (std::size_t i = 0; i < est.size(); ++i) c += ((gt[i] - mb) - Rz * (est[i] - ma)).squaredNorm();
    return c;
  };
  double best = 0.0, fbest = f(0.0);
  const double step = 0.1 * M_PI / 180.0;
  for (double psi = -M_PI; psi < M_PI; psi += step)
    if (const double v = f(psi); v < fbest) {
      fbest = v;
      best = psi;
    }
  double a = best - step, b = best + step;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int it = 0; it < 100; ++it) {
    const double c = b - g * (b - a), d = a + g * (b - a);
    if (f(c) < f(d))
      b = d;
    else
      a = c;
  }
  return 0.5 * (a + b);
}

TEST(Alignment, PosYawMatchesABruteForceYawSearch) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    // A tilted estimate: the yaw-only fit cannot remove the tilt, the optimum is still well defined.
    const Mat3 R =
        (Eigen::AngleAxisd(-2.0 + trial, Vec3::UnitZ()) * Eigen::AngleAxisd(0.05, Vec3::UnitX())).toRotationMatrix();
    const Points p = makePoints(rng, 150, R, randomVector(rng, 10.0), 1.0, 0.2);
    const Similarity T = alignPosYaw(p.est, p.gt);
    const double psi = bruteForceYaw(p.est, p.gt);
    EXPECT_NEAR(std::remainder(T.yaw() - psi, 2 * M_PI), 0.0, 1e-6) << "trial " << trial;
    // A rotation about z only, no scale.
    EXPECT_NEAR(T.R(2, 2), 1.0, 1e-15);
    EXPECT_NEAR(T.R(0, 2), 0.0, 1e-15);
    EXPECT_NEAR(T.R(2, 0), 0.0, 1e-15);
    EXPECT_EQ(T.s, 1.0);
    // The translation is the optimal one for that yaw: the residual has zero mean.
    Vec3 mean_res = Vec3::Zero();
    for (std::size_t i = 0; i < p.est.size(); ++i) mean_res += p.gt[i] - T.apply(p.est[i]);
    EXPECT_LT(mean_res.norm() / static_cast<double>(p.est.size()), 1e-12);
  }
}

TEST(Alignment, PosYawRecoversAnExactYawAndTranslation) {
  std::mt19937 rng(8);
  const Mat3 R = Eigen::AngleAxisd(2.5, Vec3::UnitZ()).toRotationMatrix();
  const Points p = makePoints(rng, 10, R, Vec3(-4, 5, 6), 1.0, 0.0);
  const Similarity T = alignPosYaw(p.est, p.gt);
  EXPECT_NEAR(T.yaw(), 2.5, 1e-12);
  EXPECT_LT((T.t - Vec3(-4, 5, 6)).norm(), 1e-10);
}

TEST(Alignment, DegenerateInputsAreRejectedWithAReason) {
  std::vector<Vec3> line, line_gt;
  for (int i = 0; i < 10; ++i) {
    line.push_back(Vec3(i, 2.0 * i, -i));
    line_gt.push_back(Vec3(i, 2.0 * i, -i) + Vec3(1, 0, 0));
  }
  try {
    alignUmeyama(line, line_gt, false);
    FAIL() << "collinear points accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
  }
  const std::vector<Vec3> two = {Vec3(0, 0, 0), Vec3(1, 0, 0)};
  EXPECT_THROW(alignUmeyama(two, two, true), InputError);
  const std::vector<Vec3> one = {Vec3(0, 0, 0)};
  EXPECT_THROW(alignPosYaw(one, one), InputError);
  const std::vector<Vec3> vertical = {Vec3(1, 1, 0), Vec3(1, 1, 1), Vec3(1, 1, 2)};
  EXPECT_THROW(alignPosYaw(vertical, vertical), InputError);
  const std::vector<Vec3> same = {Vec3(1, 1, 1), Vec3(1, 1, 1), Vec3(1, 1, 1), Vec3(1, 1, 1)};
  EXPECT_THROW(alignUmeyama(same, same, false), InputError);
  // posyaw on the collinear (but horizontally moving) line is fine.
  EXPECT_NO_THROW(alignPosYaw(line, line_gt));
  // Mismatched lengths are a programming error.
  EXPECT_THROW(align(AlignMode::kSe3, two, one), std::invalid_argument);
}

TEST(Alignment, ModeNamesRoundTrip) {
  for (AlignMode m : {AlignMode::kSe3, AlignMode::kSim3, AlignMode::kPosYaw, AlignMode::kNone})
    EXPECT_EQ(parseAlignMode(alignModeName(m)), m);
  EXPECT_THROW(parseAlignMode("SE3"), UsageError);
  EXPECT_THROW(parseAlignMode(""), UsageError);
  EXPECT_EQ(minimumAlignmentPoses(AlignMode::kNone), 0);
  EXPECT_EQ(minimumAlignmentPoses(AlignMode::kPosYaw), 2);
  EXPECT_EQ(minimumAlignmentPoses(AlignMode::kSim3), 3);
}

TEST(Alignment, NoneIsTheIdentity) {
  const std::vector<Vec3> a = {Vec3(1, 2, 3)};
  const Similarity T = align(AlignMode::kNone, a, a);
  EXPECT_EQ(T.R, Mat3::Identity());
  EXPECT_EQ(T.t, Vec3::Zero());
  EXPECT_EQ(T.s, 1.0);
}

}  // namespace
}  // namespace dvio::eval
