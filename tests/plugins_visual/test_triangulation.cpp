// Triangulation: exact recovery, statistical accuracy against the Cramér-Rao covariance, stated
// bounds under pose noise, and rejection of degenerate geometry (pure rotation, tiny baseline,
// points behind the camera or beyond the depth range).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <random>

#include "visual_msckf/triangulation.hpp"

using namespace dvio;
using namespace dvio::visual;

namespace {

constexpr double kFocal = 400.0;  // px

/// Cameras looking up (+z) along a line in x, as the upward camera under the ice.
std::vector<CameraPose> lineOfCameras(int n, double baseline, std::mt19937* rng = nullptr, double rot_sigma = 0.0) {
  std::vector<CameraPose> cams;
  std::normal_distribution<double> g(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    CameraPose c;
    const double s = n > 1 ? static_cast<double>(i) / (n - 1) : 0.0;
    c.p_CinG = Vec3(baseline * s, 0.02 * std::sin(3.0 * s), 0.0);
    c.R_CtoG = expSO3(Vec3(0.05 * std::sin(2.0 * s), -0.03 * s, 0.1 * s));
    if (rng && rot_sigma > 0) c.R_CtoG = c.R_CtoG * expSO3(rot_sigma * Vec3(g(*rng), g(*rng), g(*rng)));
    cams.push_back(c);
  }
  return cams;
}

Vec2 project(const CameraPose& c, const Vec3& p) {
  const Vec3 pc = c.R_CtoG.transpose() * (p - c.p_CinG);
  return pc.head<2>() / pc.z();
}

std::vector<RayObservation> observe(const std::vector<CameraPose>& cams, const Vec3& p, std::mt19937* rng = nullptr,
                                    double sigma_n = 0.0) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<RayObservation> obs;
  for (const auto& c : cams) {
    Vec2 uv = project(c, p);
    if (rng) uv += sigma_n * Vec2(g(*rng), g(*rng));
    obs.push_back({c, uv});
  }
  return obs;
}

}  // namespace

TEST(Triangulation, RecoversExactPoints) {
  const auto cams = lineOfCameras(5, 0.3);
  Triangulator tri;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.6, 0.6), z(0.8, 4.0);
  for (int i = 0; i < 100; ++i) {
    const double d = z(rng);
    const Vec3 p(u(rng) * d + 0.15, u(rng) * d, d);
    const auto obs = observe(cams, p);
    const auto r = tri.triangulate(obs, Triangulator::nearestToAxis(obs));
    ASSERT_TRUE(r.ok()) << toString(r.status);
    EXPECT_LT((r.p_G - p).norm(), 1e-9 * d);
    EXPECT_LT((r.p_G_linear - p).norm(), 1e-9 * d);
    EXPECT_LT(r.rms_error, 1e-12);
  }
}

TEST(Triangulation, PixelNoiseErrorMatchesCramerRaoCovariance) {
  // With σ = 1 px on every measurement and exact poses the Gauss-Newton covariance
  // σ² (Jᵀ J)⁻¹ (J from central differences of the projections, independent of the solver)
  // predicts the error: its mean NEES over many points must be close to 3.
  const auto cams = lineOfCameras(6, 0.4);
  const double sn = 1.0 / kFocal;
  Triangulator tri;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-0.4, 0.4), z(1.0, 2.5);
  double nees = 0.0;
  const int N = 1000;
  for (int i = 0; i < N; ++i) {
    const double d = z(rng);
    const Vec3 p(u(rng) * d + 0.2, u(rng) * d, d);
    const auto obs = observe(cams, p, &rng, sn);
    const auto r = tri.triangulate(obs, Triangulator::nearestToAxis(obs));
    ASSERT_TRUE(r.ok()) << toString(r.status);
    Mat3 JtJ = Mat3::Zero();
    for (const auto& c : cams) {
      Mat23 J;
      for (int k = 0; k < 3; ++k) {
        const Vec3 e = Vec3::Unit(k) * 1e-6;
        J.col(k) = (project(c, p + e) - project(c, p - e)) / 2e-6;
      }
      JtJ += J.transpose() * J;
    }
    const Vec3 err = r.p_G - p;
    nees += err.dot(JtJ * err) / (sn * sn);
  }
  nees /= N;
  // 1000 samples of a χ²(3): the mean's standard deviation is sqrt(6/1000) ≈ 0.08.
  EXPECT_GT(nees, 2.6);
  EXPECT_LT(nees, 3.4);
}

TEST(Triangulation, NoisyPosesAndPixelsWithinStatedBound) {
  // 11 clones over b = 0.27 m (0.4 m/s at 15 Hz), pose noise σ_p = 5 mm and σ_θ = 0.1°, pixel
  // noise σ_n = 1 px / 400 px.  A line fit over n evenly spaced views gives a relative depth error
  // σ_z / z ≈ (z / b) √(12 / n) √(σ_n² + σ_θ² + (σ_p / z)²): 2.3 % at 1 m, 3.5 % at 2.5 m.
  // Stated bound: median under 2.5 %, 95th percentile under 7.5 % (about 2σ at the far end).
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  Triangulator tri;
  std::uniform_real_distribution<double> u(-0.4, 0.4), z(1.0, 2.5);
  std::vector<double> rel;
  for (int i = 0; i < 400; ++i) {
    const auto truth = lineOfCameras(11, 0.27);
    const double d = z(rng);
    const Vec3 p(u(rng) * d + 0.13, u(rng) * d, d);
    auto obs = observe(truth, p, &rng, 1.0 / kFocal);
    for (auto& o : obs) {  // the filter's estimate of the poses is off
      o.camera.p_CinG += 0.005 * Vec3(g(rng), g(rng), g(rng));
      o.camera.R_CtoG = o.camera.R_CtoG * expSO3(0.1 * M_PI / 180.0 * Vec3(g(rng), g(rng), g(rng)));
    }
    const auto r = tri.triangulate(obs, Triangulator::nearestToAxis(obs));
    ASSERT_TRUE(r.ok()) << toString(r.status);
    rel.push_back((r.p_G - p).norm() / d);
  }
  std::sort(rel.begin(), rel.end());
  EXPECT_LT(rel[rel.size() * 95 / 100], 0.075);
  EXPECT_LT(rel[rel.size() / 2], 0.025);
}

TEST(Triangulation, ConditionNumberOfTwoRaysIsTwoOverOneMinusCos) {
  // Two rays at angle θ: the normal matrix 2I - b1b1ᵀ - b2b2ᵀ has eigenvalues 2, 1 + cos θ, 1 - cos θ.
  Triangulator tri(TriangulationOptions{1e12, 0.01, 1e3, 20, 1e-3, 1e-10});
  for (double b : {0.05, 0.2, 1.0}) {
    std::vector<CameraPose> cams(2);
    cams[1].p_CinG = Vec3(b, 0, 0);
    const Vec3 p(0.3 * b, 0.1, 2.0);
    const auto obs = observe(cams, p);
    const auto r = tri.triangulate(obs, 0);
    ASSERT_TRUE(r.ok());
    const Vec3 b1 = (p - cams[0].p_CinG).normalized(), b2 = (p - cams[1].p_CinG).normalized();
    const double expected = 2.0 / (1.0 - b1.dot(b2));
    EXPECT_NEAR(r.condition / expected, 1.0, 1e-9);
  }
}

TEST(Triangulation, RejectsPureRotation) {
  // Cameras at one position turning in place (the vehicle hovering and yawing): no parallax.
  std::vector<CameraPose> cams;
  for (int i = 0; i < 8; ++i) {
    CameraPose c;
    c.p_CinG = Vec3(1.0, 2.0, 0.0);
    c.R_CtoG = expSO3(Vec3(0.02 * i, -0.01 * i, 0.15 * i));
    cams.push_back(c);
  }
  std::mt19937 rng(4);
  Triangulator tri;
  for (int i = 0; i < 20; ++i) {
    const Vec3 p(1.0 + 0.1 * i, 2.0 - 0.05 * i, 1.5);
    const auto obs = observe(cams, p, &rng, 0.5 / kFocal);
    const auto r = tri.triangulate(obs, Triangulator::nearestToAxis(obs));
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.status, TriangulationStatus::IllConditioned) << toString(r.status);
  }
}

TEST(Triangulation, RejectsTooSmallBaseline) {
  Triangulator tri;
  std::mt19937 rng(5);
  // 1 mm over 11 frames at 1.5 m: parallax 0.04°, condition ~ 1e7.
  const auto tiny = lineOfCameras(11, 0.001);
  const auto obs = observe(tiny, Vec3(0.1, 0.1, 1.5), &rng, 1.0 / kFocal);
  const auto r = tri.triangulate(obs, 0);
  EXPECT_EQ(r.status, TriangulationStatus::IllConditioned);
  EXPECT_GT(r.condition, 1e4);
  // The same point with a 0.3 m baseline is fine: the check is about geometry, not the point.
  const auto good = lineOfCameras(11, 0.3);
  const auto obs2 = observe(good, Vec3(0.1, 0.1, 1.5), &rng, 1.0 / kFocal);
  EXPECT_TRUE(tri.triangulate(obs2, 0).ok());
}

TEST(Triangulation, RejectsPointsOutsideTheDepthRange) {
  TriangulationOptions o;
  o.min_depth = 0.5;
  o.max_depth = 5.0;
  Triangulator tri(o);
  const auto cams = lineOfCameras(5, 0.5);
  for (double d : {0.3, 8.0}) {
    const auto obs = observe(cams, Vec3(0.25, 0.0, d));
    EXPECT_EQ(tri.triangulate(obs, 0).status, TriangulationStatus::DepthOutOfRange) << d;
  }
  // Behind the cameras: rays that meet at negative depth.
  std::vector<RayObservation> behind;
  for (const auto& c : cams) {
    const Vec3 pc = c.R_CtoG.transpose() * (Vec3(0.25, 0.0, -2.0) - c.p_CinG);
    behind.push_back({c, pc.head<2>() / pc.z()});  // what a point 2 m behind would give
  }
  EXPECT_EQ(tri.triangulate(behind, 0).status, TriangulationStatus::DepthOutOfRange);
  EXPECT_EQ(tri.triangulate(observe(cams, Vec3(0.25, 0.0, 2.0)), 0).status, TriangulationStatus::Ok);
}

TEST(Triangulation, RefinementImprovesOnTheLinearEstimate) {
  // Levenberg-Marquardt minimizes the reprojection error that the linear stage does not: its RMS
  // residual is never larger, and its median error over many noisy points is smaller.
  const auto cams = lineOfCameras(4, 0.25);
  Triangulator tri;
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> u(-0.5, 0.5), z(1.0, 3.0);
  std::vector<double> m_lin, m_lm;
  for (int i = 0; i < 300; ++i) {
    const double d = z(rng);
    const Vec3 p(u(rng) * d, u(rng) * d, d);
    const auto obs = observe(cams, p, &rng, 2.0 / kFocal);
    const auto r = tri.triangulate(obs, Triangulator::nearestToAxis(obs));
    ASSERT_TRUE(r.ok());
    double c_lin = 0.0;
    for (const auto& o : obs) c_lin += (o.uv - project(o.camera, r.p_G_linear)).squaredNorm();
    EXPECT_LE(r.rms_error, std::sqrt(c_lin / obs.size()) + 1e-15);
    m_lin.push_back((r.p_G_linear - p).norm());
    m_lm.push_back((r.p_G - p).norm());
  }
  std::sort(m_lin.begin(), m_lin.end());
  std::sort(m_lm.begin(), m_lm.end());
  // The reprojection-error minimum is the better estimate for the typical point (its depth error
  // has heavier tails at low parallax, so the comparison is on the median).
  EXPECT_LT(m_lm[m_lm.size() / 2], m_lin[m_lin.size() / 2]);
}

TEST(Triangulation, TooFewObservations) {
  Triangulator tri;
  const auto cams = lineOfCameras(1, 0.0);
  EXPECT_EQ(tri.triangulate(observe(cams, Vec3(0, 0, 2)), 0).status, TriangulationStatus::TooFewObservations);
}
