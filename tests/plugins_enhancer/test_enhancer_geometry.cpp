// Geometry of the DVL-aided enhancement (paper §IV): the inverse of the bilinear mapping of Eq. 10
// against its forward map on random convex quadrilaterals (1e-9), parallelograms and trapezoids
// where the quadratic degenerates to a linear equation; the point-in-polygon test on edges,
// vertices and rays through vertices; bilinear interpolation of affine functions; the pose
// interpolation of Eq. 9 at λ = 0, 1/2, 1 against analytic rotations and the paper's own form.
#include <gtest/gtest.h>

#include <random>

#include "enhancer_geometry.hpp"

namespace {

using dvio::Mat3;
using dvio::Quat;
using dvio::Vec3;
using dvio::enhancer::BilinearMap;
using dvio::enhancer::Pose;
using dvio::enhancer::Vec2;
using Quad = std::array<Vec2, 4>;

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

/// Strictly convex, with every interior angle at least ~10 degrees away from 180 (no near-collinear
/// corners, where the inverse map is ill-conditioned by construction).
bool strictlyConvex(const Quad& q) {
  int sign = 0;
  for (size_t i = 0; i < 4; ++i) {
    const Vec2 e0 = q[(i + 1) % 4] - q[i], e1 = q[(i + 2) % 4] - q[(i + 1) % 4];
    const double s = cross2(e0, e1) / (e0.norm() * e1.norm());
    if (std::abs(s) < 0.17) return false;
    const int sg = s > 0 ? 1 : -1;
    if (sign == 0) sign = sg;
    if (sg != sign) return false;
  }
  return true;
}

Quad randomConvexQuad(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (;;) {
    // Corners at jittered angles around a random centre, then a random affine stretch.
    std::array<double, 4> ang{};
    for (size_t i = 0; i < 4; ++i) ang[i] = 1.5707963 * (static_cast<double>(i) + 0.35 * U(rng));
    const Vec2 c(U(rng), U(rng));
    Eigen::Matrix2d Aff;
    Aff << 1.0 + 0.5 * U(rng), 0.5 * U(rng), 0.5 * U(rng), 1.0 + 0.5 * U(rng);
    Quad q;
    for (size_t i = 0; i < 4; ++i) {
      const double r = 0.75 + 0.5 * U(rng);
      q[i] = c + 0.3 * Aff * Vec2(r * std::cos(ang[i]), r * std::sin(ang[i]));
    }
    if (U(rng) < 0.0) std::swap(q[1], q[3]);  // clockwise half of the time
    if (strictlyConvex(q)) return q;
  }
}

void expectInverseMatchesForward(const BilinearMap& m, double xi, double eta, const char* what) {
  const Vec2 uv = m.forward(xi, eta);
  const auto s = m.inverse(uv);
  ASSERT_TRUE(s.has_value()) << what << " xi " << xi << " eta " << eta;
  EXPECT_NEAR(s->x(), xi, 1e-9) << what;
  EXPECT_NEAR(s->y(), eta, 1e-9) << what;
  EXPECT_LT((m.forward(s->x(), s->y()) - uv).norm(), 1e-12) << what;
}

TEST(BilinearMapping, ForwardMapHitsTheVerticesInOrder) {
  const Quad q{Vec2(0.1, -0.2), Vec2(0.9, 0.05), Vec2(1.1, 0.8), Vec2(-0.05, 0.7)};
  const BilinearMap m = BilinearMap::fromQuad(q);
  EXPECT_LT((m.forward(0, 0) - q[0]).norm(), 1e-15);
  EXPECT_LT((m.forward(1, 0) - q[1]).norm(), 1e-15);
  EXPECT_LT((m.forward(1, 1) - q[2]).norm(), 1e-15);
  EXPECT_LT((m.forward(0, 1) - q[3]).norm(), 1e-15);
  // Edges map to straight lines: the midpoint of the square's edge is the edge's midpoint.
  EXPECT_LT((m.forward(0.5, 1) - 0.5 * (q[2] + q[3])).norm(), 1e-15);
}

TEST(BilinearMapping, InverseMatchesForwardOnRandomConvexQuadrilaterals) {
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> U01(0.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const Quad q = randomConvexQuad(rng);
    const BilinearMap m = BilinearMap::fromQuad(q);
    ASSERT_GT(std::abs(m.alpha(3)) + std::abs(m.beta(3)), 1e-6);  // a general, non-parallelogram quad
    for (int j = 0; j < 10; ++j) expectInverseMatchesForward(m, U01(rng), U01(rng), "interior");
    // The boundary of the square: edges and corners.
    expectInverseMatchesForward(m, 0.0, U01(rng), "edge xi=0");
    expectInverseMatchesForward(m, 1.0, U01(rng), "edge xi=1");
    expectInverseMatchesForward(m, U01(rng), 0.0, "edge eta=0");
    expectInverseMatchesForward(m, U01(rng), 1.0, "edge eta=1");
    expectInverseMatchesForward(m, 1.0, 1.0, "corner");
    expectInverseMatchesForward(m, 0.0, 0.0, "corner");
    // A convex quadrilateral is the one-to-one image of the square: outside points have no root.
    EXPECT_FALSE(m.inverse(m.forward(1.05 + U01(rng), U01(rng))).has_value());
    EXPECT_FALSE(m.inverse(m.forward(U01(rng), -0.05 - U01(rng))).has_value());
  }
}

TEST(BilinearMapping, ParallelogramsMakeTheQuadraticLinear) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0), U01(0.0, 1.0);
  for (int k = 0; k < 500; ++k) {
    const Vec2 q0(U(rng), U(rng)), e1(0.5 + U01(rng), 0.4 * U(rng)), e2(0.4 * U(rng), 0.5 + U01(rng));
    const Quad q{q0, q0 + e1, q0 + e1 + e2, q0 + e2};
    const BilinearMap m = BilinearMap::fromQuad(q);
    // α3, β3 vanish (to round-off), hence A = α3 β2 − α2 β3 does.
    EXPECT_LT(std::abs(m.alpha(3)) + std::abs(m.beta(3)), 1e-14);
    for (int j = 0; j < 5; ++j) expectInverseMatchesForward(m, U01(rng), U01(rng), "parallelogram");
    expectInverseMatchesForward(m, 1.0, 0.0, "parallelogram corner");
  }
  // An exact rectangle (A = 0 exactly) and the inverse of the affine map in closed form.
  const BilinearMap r = BilinearMap::fromQuad({Vec2(1, 2), Vec2(3, 2), Vec2(3, 6), Vec2(1, 6)});
  EXPECT_EQ(r.alpha(3), 0.0);
  EXPECT_EQ(r.beta(3), 0.0);
  const auto s = r.inverse(Vec2(2.5, 3.0));
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->x(), 0.75, 1e-15);
  EXPECT_NEAR(s->y(), 0.25, 1e-15);
}

TEST(BilinearMapping, TrapezoidWithVanishingLeadingCoefficient) {
  // q0q3 ∥ q1q2: α3 = 0 and (α2, β2) ∥ (α3, β3), so A = 0 although the map is not affine (β3 ≠ 0).
  const BilinearMap m = BilinearMap::fromQuad({Vec2(0, 0), Vec2(1, 0), Vec2(1, 2), Vec2(0, 1)});
  EXPECT_EQ(m.alpha(3) * m.beta(2) - m.alpha(2) * m.beta(3), 0.0);
  EXPECT_NE(m.beta(3), 0.0);
  for (double xi : {0.0, 0.2, 0.5, 0.9, 1.0})
    for (double eta : {0.0, 0.3, 0.7, 1.0}) expectInverseMatchesForward(m, xi, eta, "trapezoid");
  // Nearly a parallelogram: A tiny but not zero, the quadratic's large root is outside the square.
  const Vec2 d(1e-10, -2e-10);
  const BilinearMap n = BilinearMap::fromQuad({Vec2(0, 0), Vec2(1, 0.2), Vec2(1.3, 1.2) + d, Vec2(0.3, 1.0)});
  for (double xi : {0.0, 0.4, 1.0})
    for (double eta : {0.0, 0.6, 1.0}) expectInverseMatchesForward(n, xi, eta, "near parallelogram");
}

TEST(BilinearMapping, InterpolationReproducesAffineFunctions) {
  // The isoparametric property behind the inverse-depth interpolation: f(u, v) affine is recovered
  // exactly from its values at the vertices, on any quadrilateral.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U01(0.0, 1.0);
  const auto f = [](const Vec2& p) { return 0.7 - 1.3 * p.x() + 0.4 * p.y(); };
  for (int k = 0; k < 100; ++k) {
    const Quad q = randomConvexQuad(rng);
    const BilinearMap m = BilinearMap::fromQuad(q);
    const std::array<double, 4> fv{f(q[0]), f(q[1]), f(q[2]), f(q[3])};
    const Vec2 uv = m.forward(U01(rng), U01(rng));
    const auto s = m.inverse(uv);
    ASSERT_TRUE(s.has_value());
    EXPECT_NEAR(dvio::enhancer::bilinearInterpolate(fv, s->x(), s->y()), f(uv), 1e-12);
  }
  EXPECT_DOUBLE_EQ(dvio::enhancer::bilinearInterpolate({1, 2, 3, 4}, 0.0, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(dvio::enhancer::bilinearInterpolate({1, 2, 3, 4}, 1.0, 1.0), 3.0);
  EXPECT_DOUBLE_EQ(dvio::enhancer::bilinearInterpolate({1, 2, 3, 4}, 0.5, 0.5), 2.5);
}

// ------------------------------------------------------------------ point in polygon

TEST(PointInPolygon, InteriorEdgesAndVerticesCountAsInside) {
  using dvio::enhancer::pointInPolygon;
  const Quad sq{Vec2(0, 0), Vec2(1, 0), Vec2(1, 1), Vec2(0, 1)};
  EXPECT_TRUE(pointInPolygon(sq, Vec2(0.5, 0.5)));
  for (const Vec2& v : sq) EXPECT_TRUE(pointInPolygon(sq, v)) << v.transpose();
  for (size_t i = 0; i < 4; ++i) EXPECT_TRUE(pointInPolygon(sq, 0.5 * (sq[i] + sq[(i + 1) % 4])));
  EXPECT_TRUE(pointInPolygon(sq, Vec2(1.0, 0.3)));  // on the right edge, where the ray starts on it
  EXPECT_TRUE(pointInPolygon(sq, Vec2(0.3, 1.0)));  // on the top edge (horizontal)
  EXPECT_FALSE(pointInPolygon(sq, Vec2(1.0 + 1e-9, 0.5)));
  EXPECT_FALSE(pointInPolygon(sq, Vec2(0.5, -1e-9)));
  EXPECT_FALSE(pointInPolygon(sq, Vec2(-1e-9, -1e-9)));
  EXPECT_FALSE(pointInPolygon(sq, Vec2(2.0, 0.5)));
  // Either orientation.
  const Quad cw{sq[0], sq[3], sq[2], sq[1]};
  EXPECT_TRUE(pointInPolygon(cw, Vec2(0.2, 0.9)));
  EXPECT_FALSE(pointInPolygon(cw, Vec2(-0.2, 0.9)));
}

TEST(PointInPolygon, RaysThroughVerticesAreCountedOnce) {
  using dvio::enhancer::pointInPolygon;
  // A diamond: the +x ray from (−0.5, 0) passes exactly through the vertex (1, 0).
  const Quad d{Vec2(0, -1), Vec2(1, 0), Vec2(0, 1), Vec2(-1, 0)};
  EXPECT_TRUE(pointInPolygon(d, Vec2(-0.5, 0.0)));
  EXPECT_TRUE(pointInPolygon(d, Vec2(0.0, 0.0)));
  EXPECT_FALSE(pointInPolygon(d, Vec2(-2.0, 0.0)));  // through both side vertices: outside
  EXPECT_FALSE(pointInPolygon(d, Vec2(0.0, 1.5)));   // above the top vertex
  EXPECT_TRUE(pointInPolygon(d, Vec2(0.5, 0.5)));    // on an edge
  EXPECT_FALSE(pointInPolygon(d, Vec2(0.5 + 1e-9, 0.5 + 1e-9)));
  // A non-convex chevron: the notch is outside, the reflex vertex on the boundary.
  const Quad c{Vec2(0, 0), Vec2(2, 1), Vec2(0, 2), Vec2(1, 1)};
  EXPECT_FALSE(pointInPolygon(c, Vec2(0.3, 1.0)));
  EXPECT_TRUE(pointInPolygon(c, Vec2(1.5, 1.0)));
  EXPECT_TRUE(pointInPolygon(c, Vec2(1.0, 1.0)));
}

TEST(PointInPolygon, BoundaryOrderSortsBeamsAroundTheirCentroid) {
  // Beams numbered in opposite pairs (1-2 fore-aft, 3-4 port-starboard) still give a simple quad.
  const Quad pts{Vec2(1, 0), Vec2(-1, 0), Vec2(0, 1), Vec2(0, -1)};
  const std::array<int, 4> o = dvio::enhancer::boundaryOrder(pts);
  Quad q;
  for (size_t i = 0; i < 4; ++i) q[i] = pts[static_cast<size_t>(o[i])];
  EXPECT_TRUE(strictlyConvex(q));
  EXPECT_TRUE(dvio::enhancer::pointInPolygon(q, Vec2(0.2, 0.2)));
}

// ------------------------------------------------------------------ Eq. 9

TEST(PoseInterpolation, EndsAndMiddleMatchTheAnalyticGeodesic) {
  const Vec3 axis = Vec3(0.3, -0.5, 0.8).normalized();
  const double angle = 0.9;
  const Mat3 Ra = dvio::rotationFromRpy(0.1, -0.2, 1.3);
  const Mat3 Rb = Ra * Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  const Pose a{Ra, Vec3(1.0, 2.0, -3.0)}, b{Rb, Vec3(2.0, 0.0, -2.0)};
  const Pose p0 = dvio::enhancer::interpolatePose(a, b, 0.0);
  const Pose p1 = dvio::enhancer::interpolatePose(a, b, 1.0);
  const Pose pm = dvio::enhancer::interpolatePose(a, b, 0.5);
  EXPECT_LT((p0.R_ItoG - Ra).norm(), 1e-14);
  EXPECT_LT((p0.p - a.p).norm(), 1e-15);
  EXPECT_LT((p1.R_ItoG - Rb).norm(), 1e-14);
  EXPECT_LT((p1.p - b.p).norm(), 1e-15);
  // Halfway: half the relative rotation about the same axis, the midpoint of the positions.
  EXPECT_LT((pm.R_ItoG - Ra * Eigen::AngleAxisd(0.5 * angle, axis).toRotationMatrix()).norm(), 1e-14);
  EXPECT_LT((pm.p - Vec3(1.5, 1.0, -2.5)).norm(), 1e-15);

  // The paper's own form, Eq. 9b, for the global-to-IMU rotation: ^I_G R = exp(λ log(Rb Raᵀ)) Ra.
  for (double lambda : {0.0, 0.25, 0.5, 0.8, 1.0}) {
    const Mat3 Ga = Ra.transpose(), Gb = Rb.transpose();
    const Mat3 G = dvio::expSO3(lambda * dvio::logSO3(Gb * Ga.transpose())) * Ga;
    EXPECT_LT((dvio::enhancer::interpolatePose(a, b, lambda).R_ItoG - G.transpose()).norm(), 1e-13) << lambda;
  }
  EXPECT_DOUBLE_EQ(dvio::enhancer::interpolationLambda(12.5, 12.0, 13.0), 0.5);
}

TEST(PoseInterpolation, PoseAtTimeUsesTheBracketingClonesAndSkipsOutsideTheSpan) {
  std::map<double, dvio::PoseVarConstPtr> clones;
  const Mat3 R0 = Mat3::Identity(), R1 = Eigen::AngleAxisd(0.4, Vec3::UnitZ()).toRotationMatrix();
  const Mat3 R2 = R1 * Eigen::AngleAxisd(0.2, Vec3::UnitX()).toRotationMatrix();
  clones[10.0] = std::make_shared<dvio::PoseVar>("c0", 10.0, Quat(R0), Vec3(0, 0, 0));
  clones[11.0] = std::make_shared<dvio::PoseVar>("c1", 11.0, Quat(R1), Vec3(1, 0, 0));
  clones[13.0] = std::make_shared<dvio::PoseVar>("c2", 13.0, Quat(R2), Vec3(1, 2, 0));
  EXPECT_FALSE(dvio::enhancer::poseAtTime(clones, 9.99).has_value());
  EXPECT_FALSE(dvio::enhancer::poseAtTime(clones, 13.01).has_value());
  auto at = dvio::enhancer::poseAtTime(clones, 10.0);
  ASSERT_TRUE(at.has_value());
  EXPECT_LT((at->R_ItoG - R0).norm(), 1e-15);
  at = dvio::enhancer::poseAtTime(clones, 13.0);
  ASSERT_TRUE(at.has_value());
  EXPECT_LT((at->p - Vec3(1, 2, 0)).norm(), 1e-15);
  at = dvio::enhancer::poseAtTime(clones, 10.25);  // λ = 1/4 between c0 and c1
  ASSERT_TRUE(at.has_value());
  EXPECT_LT((at->R_ItoG - Eigen::AngleAxisd(0.1, Vec3::UnitZ()).toRotationMatrix()).norm(), 1e-14);
  EXPECT_LT((at->p - Vec3(0.25, 0, 0)).norm(), 1e-15);
  at = dvio::enhancer::poseAtTime(clones, 12.5);  // λ = 3/4 between c1 and c2
  ASSERT_TRUE(at.has_value());
  EXPECT_LT((at->R_ItoG - R1 * Eigen::AngleAxisd(0.15, Vec3::UnitX()).toRotationMatrix()).norm(), 1e-14);
  EXPECT_LT((at->p - Vec3(1, 1.5, 0)).norm(), 1e-15);
  EXPECT_FALSE(dvio::enhancer::poseAtTime({}, 10.0).has_value());
}

TEST(DvlCloud, ZSpreadAndIncompletePings) {
  const std::array<Vec3, 4> dirs{Vec3(0.3, 0.3, 1), Vec3(-0.3, 0.3, 1), Vec3(-0.3, -0.3, 1), Vec3(0.3, -0.3, 1)};
  const auto c = dvio::enhancer::cloudFromRanges(1.0, {1.0, 2.0, 1.5, 1.2}, dirs);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->p_D[1].norm(), 2.0, 1e-15);
  EXPECT_LT((c->p_D[0] / c->p_D[0].norm() - dirs[0].normalized()).norm(), 1e-15);
  EXPECT_FALSE(dvio::enhancer::cloudFromRanges(1.0, {1.0, std::nan(""), 1.5, 1.2}, dirs).has_value());
  EXPECT_FALSE(dvio::enhancer::cloudFromRanges(1.0, {1.0, 1.0, 0.0, 1.2}, dirs).has_value());
  // σ of {1, 1, 1, 2} = sqrt(3)/4.
  const std::array<Vec3, 4> p{Vec3(0, 0, 1), Vec3(5, 0, 1), Vec3(0, 5, 1), Vec3(3, 3, 2)};
  EXPECT_NEAR(dvio::enhancer::zStandardDeviation(p), std::sqrt(3.0) / 4.0, 1e-15);
}

}  // namespace
