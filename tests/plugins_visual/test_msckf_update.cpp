// Nullspace projection (Eq. 9-10), per-feature chi-square test, stacking and compression.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <random>
#include <utility>

#include "visual_msckf/msckf_update.hpp"
#include "visual_msckf/triangulation.hpp"

using namespace dvio;
using namespace dvio::visual;

namespace {

struct Scene {
  std::vector<ClonePose> clones;
  CameraExtrinsic ext;
};

/// n clones of an upward camera driving along x (0.4 m/s at 15 Hz), with a tilted extrinsic.
Scene makeScene(int n, double spacing = 0.027) {
  Scene s;
  s.ext.R_CtoI = rotationFromRpy(0.02, -0.03, 1.5707963267948966);
  s.ext.p_CinI = Vec3(0.15, -0.02, 0.08);
  for (int i = 0; i < n; ++i) {
    ClonePose c;
    c.R_ItoG = rotationFromRpy(0.03 * std::sin(0.7 * i), 0.02 * std::cos(0.5 * i), 0.01 * i);
    c.p_IinG = Vec3(spacing * i, 0.004 * i * std::sin(0.3 * i), 0.002 * i);
    s.clones.push_back(c);
  }
  return s;
}

Vec3 pointInView(const Scene& s, int clone, double u, double v, double depth) {
  const CameraPose c = cameraPose(s.clones[static_cast<size_t>(clone)], s.ext);
  return c.R_CtoG * Vec3(u * depth, v * depth, depth) + c.p_CinG;
}

Vec2 measure(const Scene& s, int clone, const Vec3& p) {
  const Vec3 pc = pointInCamera(s.clones[static_cast<size_t>(clone)], s.ext, p);
  return pc.head<2>() / pc.z();
}

Eigen::MatrixXd randomCovariance(int n, std::mt19937& rng, double rot_sigma, double pos_sigma) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = g(rng);
  Eigen::MatrixXd P = 0.3 * A * A.transpose() / n;
  P.diagonal().array() += 1.0;
  Eigen::VectorXd s(n);
  for (int i = 0; i < n; ++i) s(i) = (i % 6) < 3 ? rot_sigma : pos_sigma;
  return s.asDiagonal() * P * s.asDiagonal();
}

MsckfUpdateOptions noiseOptions(double fx, double fy, double sigma_px) {
  MsckfUpdateOptions o;
  o.sigma_u = sigma_px / fx;
  o.sigma_v = sigma_px / fy;
  return o;
}

}  // namespace

TEST(NullspaceProjection, IsOrthogonalToTheFeatureJacobian) {
  const Scene s = makeScene(7);
  MsckfUpdateBuilder b(noiseOptions(400, 400, 1.0));
  const int cols = 6 * 7 + 6;
  b.reset(s.clones, s.ext, true, Eigen::MatrixXd::Identity(cols, cols));
  const Vec3 p = pointInView(s, 3, 0.1, -0.2, 1.7);
  std::vector<SlotObservation> obs;
  for (int i = 0; i < 7; ++i) obs.push_back({i, measure(s, i, p) + Vec2(1e-3 * std::sin(i), 2e-3 * std::cos(i))});
  Eigen::MatrixXd Hx, Hf;
  Eigen::VectorXd r;
  ASSERT_TRUE(b.linearize(p, obs, Hx, Hf, r));
  const int m = static_cast<int>(r.size());
  ASSERT_EQ(m, 14);

  // Nᵀ itself: project the identity.
  Eigen::MatrixXd Hf1 = Hf, I = Eigen::MatrixXd::Identity(m, m);
  Eigen::VectorXd r1 = r;
  ASSERT_EQ(MsckfUpdateBuilder::nullspaceProject(Hf1, I, r1), m - 3);
  const Eigen::MatrixXd Nt = I.bottomRows(m - 3);
  EXPECT_LT((Nt * Hf).norm(), 1e-12 * Hf.norm());                                    // Nᵀ H_f = 0
  EXPECT_LT((Nt * Nt.transpose() - Eigen::MatrixXd::Identity(m - 3, m - 3)).norm(), 1e-12);  // orthonormal
  // Rank-3 H_f: Nᵀ spans the whole left nullspace (dimension m - 3).
  EXPECT_EQ(Eigen::FullPivLU<Eigen::MatrixXd>(Nt).rank(), m - 3);

  // In place on H_x, r and a symmetric M: the same as multiplying by Nᵀ.
  Eigen::MatrixXd Hf2 = Hf, Hx2 = Hx;
  Eigen::VectorXd r2 = r;
  Eigen::MatrixXd M = Hx * Hx.transpose() + Eigen::MatrixXd::Identity(m, m);
  const Eigen::MatrixXd M0 = M;
  MsckfUpdateBuilder::nullspaceProject(Hf2, Hx2, r2, &M);
  EXPECT_LT((Hx2.bottomRows(m - 3) - Nt * Hx).norm(), 1e-10 * Hx.norm());
  EXPECT_LT((r2.tail(m - 3) - Nt * r).norm(), 1e-10 * (1 + r.norm()));
  EXPECT_LT((M.bottomRightCorner(m - 3, m - 3) - Nt * M0 * Nt.transpose()).norm(), 1e-10 * M0.norm());
}

TEST(NullspaceProjection, RemovesFirstOrderFeatureError) {
  // Moving the linearization point by δ changes the raw residual by H_f δ but the projected one only
  // at second order.
  const Scene s = makeScene(9);
  MsckfUpdateBuilder b(noiseOptions(400, 400, 1.0));
  b.reset(s.clones, s.ext, false, Eigen::MatrixXd::Identity(54, 54));
  const Vec3 p = pointInView(s, 4, -0.2, 0.1, 1.4);
  std::vector<SlotObservation> obs;
  for (int i = 0; i < 9; ++i) obs.push_back({i, measure(s, i, p)});
  Eigen::MatrixXd Hx, Hf, I;
  Eigen::VectorXd r0, r1;
  ASSERT_TRUE(b.linearize(p, obs, Hx, Hf, r0));
  const int m = static_cast<int>(r0.size());
  I.setIdentity(m, m);
  Eigen::VectorXd tmp = r0;
  Eigen::MatrixXd Hf1 = Hf;
  MsckfUpdateBuilder::nullspaceProject(Hf1, I, tmp);
  const Eigen::MatrixXd Nt = I.bottomRows(m - 3);
  for (const Vec3& dir : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.3, -0.4, 0.87)}) {
    const Vec3 delta = 1e-4 * dir.normalized();
    ASSERT_TRUE(b.linearize(p + delta, obs, Hx, Hf, r1));
    const Eigen::VectorXd dr = r1 - r0;
    EXPECT_GT(dr.norm(), 1e-3);  // whitened: 0.1 mm at 1.4 m is ~0.03 px per view
    EXPECT_LT((Nt * dr).norm(), 2e-3 * dr.norm());
  }
}

TEST(FeatureUpdate, ChiSquareMatchesTheDenseInnovationCovariance) {
  // The per-feature test uses H_x P H_xᵀ built from the Jacobian blocks; it must equal the dense
  // rₒᵀ (Hₒ P Hₒᵀ + I)⁻¹ rₒ computed from the stacked rows.
  std::mt19937 rng(3);
  const Scene s = makeScene(11);
  const int cols = 66 + 6;
  const Eigen::MatrixXd P = randomCovariance(cols, rng, 0.01, 0.02);
  MsckfUpdateBuilder b(noiseOptions(400, 380, 1.0));
  b.reset(s.clones, s.ext, true, P);
  const Vec3 p = pointInView(s, 5, 0.05, 0.1, 1.6);
  std::vector<SlotObservation> obs;
  for (int i = 2; i < 11; i += 1) obs.push_back({i, measure(s, i, p) + Vec2(2e-3 * std::sin(3 * i), 1e-3)});
  FeatureStats st;
  b.addFeature(p, obs, &st);
  const Eigen::MatrixXd Ho = b.stackedH();
  const Eigen::VectorXd ro = b.stackedR();
  ASSERT_EQ(Ho.rows(), 2 * 9 - 3);
  Eigen::MatrixXd S = Ho * P * Ho.transpose();
  S.diagonal().array() += 1.0;
  const double chi2 = ro.dot(S.ldlt().solve(ro));
  EXPECT_NEAR(st.chi2, chi2, 1e-9 * chi2);
  EXPECT_EQ(st.dof, 15);
}

TEST(FeatureUpdate, ChiSquareIsConsistentOverMonteCarlo) {
  // Clones estimated with errors drawn from P, pixel noise 1 px with f_x = 450, f_y = 350: the
  // statistic of correctly modelled features is χ²(2n - 3).  About 95 % pass the 95 % gate and the
  // mean of χ²/dof is 1, which also checks that σ_px is converted with the focal lengths.
  std::mt19937 rng(4);
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = 8, cols = 6 * n + 6;
  const Scene truth = makeScene(n, 0.04);
  const Eigen::MatrixXd P = randomCovariance(cols, rng, 0.002, 0.003);
  const Eigen::MatrixXd L = P.llt().matrixL();
  MsckfUpdateBuilder b(noiseOptions(450, 350, 1.0));
  Triangulator tri;
  int passed = 0, trials = 0;
  double ratio = 0.0;
  std::uniform_real_distribution<double> u(-0.3, 0.3), d(1.0, 2.0);
  for (int t = 0; t < 600; ++t) {
    Eigen::VectorXd z(cols);
    for (int i = 0; i < cols; ++i) z(i) = g(rng);
    const Eigen::VectorXd err = L * z;  // x = x̂ ⊞ err
    Scene est = truth;
    for (int i = 0; i < n; ++i) {
      est.clones[static_cast<size_t>(i)].R_ItoG = truth.clones[static_cast<size_t>(i)].R_ItoG * expSO3(-err.segment<3>(6 * i));
      est.clones[static_cast<size_t>(i)].p_IinG = truth.clones[static_cast<size_t>(i)].p_IinG - err.segment<3>(6 * i + 3);
    }
    est.ext.R_CtoI = truth.ext.R_CtoI * expSO3(-err.segment<3>(6 * n));
    est.ext.p_CinI = truth.ext.p_CinI - err.segment<3>(6 * n + 3);
    const Vec3 p = pointInView(truth, n / 2, u(rng), u(rng), d(rng));
    std::vector<SlotObservation> obs;
    std::vector<RayObservation> rays;
    for (int i = 0; i < n; ++i) {
      const Vec2 uv = measure(truth, i, p) + Vec2(g(rng) / 450.0, g(rng) / 350.0);
      obs.push_back({i, uv});
      rays.push_back({cameraPose(est.clones[static_cast<size_t>(i)], est.ext), uv});
    }
    const auto tr = tri.triangulate(rays, Triangulator::nearestToAxis(rays));
    ASSERT_TRUE(tr.ok());
    b.reset(est.clones, est.ext, true, P);
    FeatureStats st;
    const FeatureVerdict v = b.addFeature(tr.p_G, obs, &st);
    ASSERT_NE(v, FeatureVerdict::RejectedProjection);
    ++trials;
    passed += v == FeatureVerdict::Accepted ? 1 : 0;
    ratio += st.chi2 / st.dof;
  }
  const double frac = static_cast<double>(passed) / trials;
  EXPECT_GT(frac, 0.92);
  EXPECT_LT(frac, 0.98);
  EXPECT_NEAR(ratio / trials, 1.0, 0.1);
}

namespace {

/// Mean χ²/dof and the accepted fraction of `trials` features seen through `cam` with 1 px noise
/// added to the pixel, as in the previous test but with points over a wide field of view.
std::pair<double, double> lensMonteCarlo(const CameraModel& cam, const MsckfUpdateOptions& opt, int trials) {
  std::mt19937 rng(9);
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = 8, cols = 6 * n + 6;
  const Scene truth = makeScene(n, 0.04);
  const Eigen::MatrixXd P = randomCovariance(cols, rng, 0.002, 0.003);
  const Eigen::MatrixXd L = P.llt().matrixL();
  MsckfUpdateBuilder b(opt);
  Triangulator tri;
  int passed = 0;
  double ratio = 0.0;
  std::uniform_real_distribution<double> u(-1.4, 1.4), d(1.0, 2.0);
  for (int t = 0; t < trials; ++t) {
    Eigen::VectorXd z(cols);
    for (int i = 0; i < cols; ++i) z(i) = g(rng);
    const Eigen::VectorXd err = L * z;
    Scene est = truth;
    for (int i = 0; i < n; ++i) {
      est.clones[static_cast<size_t>(i)].R_ItoG = truth.clones[static_cast<size_t>(i)].R_ItoG * expSO3(-err.segment<3>(6 * i));
      est.clones[static_cast<size_t>(i)].p_IinG = truth.clones[static_cast<size_t>(i)].p_IinG - err.segment<3>(6 * i + 3);
    }
    est.ext.R_CtoI = truth.ext.R_CtoI * expSO3(-err.segment<3>(6 * n));
    est.ext.p_CinI = truth.ext.p_CinI - err.segment<3>(6 * n + 3);
    const Vec3 p = pointInView(truth, n / 2, u(rng), u(rng), d(rng));
    std::vector<SlotObservation> obs;
    std::vector<RayObservation> rays;
    for (int i = 0; i < n; ++i) {
      // What the front end does: a pixel with noise, undistorted to the normalized plane.
      const Vec2 px = cam.project(measure(truth, i, p)) + Vec2(g(rng), g(rng));
      const Vec2 uv = cam.undistort(px);
      obs.push_back({i, uv});
      rays.push_back({cameraPose(est.clones[static_cast<size_t>(i)], est.ext), uv});
    }
    const auto tr = tri.triangulate(rays, Triangulator::nearestToAxis(rays));
    if (!tr.ok()) ADD_FAILURE() << "triangulation failed in trial " << t;
    b.reset(est.clones, est.ext, true, P);
    FeatureStats st;
    const FeatureVerdict v = b.addFeature(tr.p_G, obs, &st);
    if (v == FeatureVerdict::RejectedProjection) ADD_FAILURE() << "projection rejected in trial " << t;
    passed += v == FeatureVerdict::Accepted ? 1 : 0;
    ratio += st.chi2 / st.dof;
  }
  return {ratio / trials, static_cast<double>(passed) / trials};
}

}  // namespace

TEST(FeatureUpdate, PixelResidualsAreConsistentThroughEachLensModel) {
  // With the camera model in the options the residual is in pixels: χ²/dof averages 1 for a barrel
  // radtan lens and for an equidistant fisheye, over points up to 54 degrees off the axis.  Without
  // it, σ_px / f on the normalized plane misstates the noise away from the centre of the fisheye.
  CameraModel radtan;
  radtan.dist = {-0.12, 0.02, 8e-4, -5e-4};
  CameraModel fisheye;
  fisheye.model = DistortionModel::Equidistant;
  fisheye.fx = fisheye.fy = 400.0;
  fisheye.dist = {0.0035, 0.0007, -0.0021, 0.0002};
  for (const CameraModel& cam : {radtan, fisheye}) {
    MsckfUpdateOptions o;
    o.camera = cam;
    o.sigma_px = 1.0;
    const auto [ratio, frac] = lensMonteCarlo(cam, o, 500);
    EXPECT_NEAR(ratio, 1.0, 0.1) << toString(cam.model);
    EXPECT_GT(frac, 0.92) << toString(cam.model);
    EXPECT_LT(frac, 0.98) << toString(cam.model);
  }
  const auto [ratio_focal, frac_focal] = lensMonteCarlo(fisheye, noiseOptions(fisheye.fx, fisheye.fy, 1.0), 500);
  EXPECT_GT(std::abs(ratio_focal - 1.0), 0.3) << "sigma_px / f is wrong on a fisheye (mean chi2/dof "
                                              << ratio_focal << ", accepted " << frac_focal << ")";
}

TEST(FeatureUpdate, GateRejectsAnOutlierTrack) {
  const Scene s = makeScene(8);
  const int cols = 48;
  MsckfUpdateBuilder b(noiseOptions(400, 400, 1.0));
  b.reset(s.clones, s.ext, false, 1e-6 * Eigen::MatrixXd::Identity(cols, cols));
  const Vec3 p = pointInView(s, 4, 0.1, 0.1, 1.5);
  std::vector<SlotObservation> obs;
  for (int i = 0; i < 8; ++i) obs.push_back({i, measure(s, i, p)});
  EXPECT_EQ(b.addFeature(p, obs), FeatureVerdict::Accepted);
  const int rows = b.rows();
  obs[5].uv += Vec2(20.0 / 400.0, 0.0);  // a 20 px jump (e.g. a bubble passing)
  Triangulator tri;
  std::vector<RayObservation> rays;
  for (const auto& o : obs) rays.push_back({cameraPose(s.clones[static_cast<size_t>(o.slot)], s.ext), o.uv});
  const auto tr = tri.triangulate(rays, 0);
  ASSERT_TRUE(tr.ok());
  FeatureStats st;
  EXPECT_EQ(b.addFeature(tr.p_G, obs, &st), FeatureVerdict::RejectedChi2);
  EXPECT_GT(st.chi2, st.threshold);
  EXPECT_EQ(b.rows(), rows);  // nothing appended
  EXPECT_EQ(b.features(), 1);
  // Without the gate (the iterated update's relinearization of a feature that passed it at the
  // prior) the same track is appended, and its statistics still report the test it would fail.
  FeatureStats ungated;
  EXPECT_EQ(b.addFeature(tr.p_G, obs, &ungated, /*gate=*/false), FeatureVerdict::Accepted);
  EXPECT_NEAR(ungated.chi2, st.chi2, 1e-9 * st.chi2);
  EXPECT_EQ(b.features(), 2);
  EXPECT_EQ(b.rows(), rows + 2 * 8 - 3);
}

namespace {
/// Reference EKF update with noise I.
void ekf(const Eigen::MatrixXd& P, const Eigen::MatrixXd& H, const Eigen::VectorXd& r, Eigen::VectorXd& dx,
         Eigen::MatrixXd& Pn) {
  Eigen::MatrixXd S = H * P * H.transpose();
  S.diagonal().array() += 1.0;
  const Eigen::MatrixXd K = P * H.transpose() * S.inverse();
  dx = K * r;
  Pn = P - K * H * P;
}
}  // namespace

TEST(Compression, QrAndInformationFactorsGiveTheUncompressedUpdate) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = 11, cols = 6 * n + 6;
  const Scene s = makeScene(n);
  const Eigen::MatrixXd P = randomCovariance(cols, rng, 0.003, 0.01);
  MsckfUpdateBuilder b(noiseOptions(400, 400, 1.0));
  b.reset(s.clones, s.ext, true, P);
  std::uniform_real_distribution<double> u(-0.4, 0.4), d(1.0, 2.5);
  std::uniform_int_distribution<int> first(0, 5), len(3, 11);
  for (int f = 0; f < 45; ++f) {
    const int a = first(rng), e = std::min(n, a + len(rng));
    const Vec3 p = pointInView(s, (a + e) / 2, u(rng), u(rng), d(rng));
    std::vector<SlotObservation> obs;
    for (int i = a; i < e; ++i) obs.push_back({i, measure(s, i, p) + Vec2(g(rng), g(rng)) / 400.0});
    b.addFeature(p, obs);
  }
  ASSERT_GT(b.rows(), cols);  // compression pays
  const Eigen::MatrixXd H = b.stackedH();
  const Eigen::VectorXd r = b.stackedR();
  // The information form's Σ ‖rₒ‖² (rᵀ Π r per feature, the iterated update's cost) is the squared
  // norm of the rows the Householder projection stacked.
  EXPECT_NEAR(b.residualSquaredNorm(), r.squaredNorm(), 1e-9 * r.squaredNorm());
  Eigen::VectorXd dx_ref, dx;
  Eigen::MatrixXd P_ref, Pn;
  ekf(P, H, r, dx_ref, P_ref);
  for (Compression c : {Compression::Qr, Compression::Information}) {
    Eigen::MatrixXd Hc;
    Eigen::VectorXd rc;
    b.compress(c, Hc, rc);
    EXPECT_LE(Hc.rows(), cols);
    const Eigen::MatrixXd HtH = H.transpose() * H;
    EXPECT_LT((Hc.transpose() * Hc - HtH).norm(), 1e-9 * HtH.norm());
    EXPECT_LT((Hc.transpose() * rc - H.transpose() * r).norm(), 1e-8 * (H.transpose() * r).norm());
    ekf(P, Hc, rc, dx, Pn);
    EXPECT_LT((dx - dx_ref).norm(), 1e-8 * dx_ref.norm()) << static_cast<int>(c);
    EXPECT_LT((Pn - P_ref).norm(), 1e-8 * P_ref.norm()) << static_cast<int>(c);
  }
}

TEST(Compression, SmallSystemIsPassedThrough) {
  const Scene s = makeScene(6);
  MsckfUpdateBuilder b(noiseOptions(400, 400, 1.0));
  b.reset(s.clones, s.ext, false, Eigen::MatrixXd::Identity(36, 36));
  const Vec3 p = pointInView(s, 2, 0.0, 0.1, 1.5);
  std::vector<SlotObservation> obs;
  for (int i = 0; i < 4; ++i) obs.push_back({i, measure(s, i, p)});
  ASSERT_EQ(b.addFeature(p, obs), FeatureVerdict::Accepted);
  Eigen::MatrixXd Hc;
  Eigen::VectorXd rc;
  b.compress(Compression::Qr, Hc, rc);
  EXPECT_EQ(Hc.rows(), 5);
  EXPECT_LT((Hc - b.stackedH()).norm(), 1e-15);
  b.compress(Compression::Information, Hc, rc);
  EXPECT_LE(Hc.rows(), 5);  // the rank of the stacked rows
  EXPECT_LT((Hc.transpose() * Hc - b.stackedH().transpose() * b.stackedH()).norm(), 1e-9 * b.stackedH().squaredNorm());
}

TEST(Chi2Table, MatchesKnownQuantiles) {
  Chi2Table t(0.95);
  EXPECT_NEAR(t.quantile(1), 3.841458820694124, 1e-9);
  EXPECT_NEAR(t.quantile(2), 5.991464547107979, 1e-9);
  EXPECT_NEAR(t.quantile(10), 18.307038053275146, 1e-9);
  Chi2Table t99(0.99);
  EXPECT_NEAR(t99.quantile(3), 11.344866730144373, 1e-9);
}
