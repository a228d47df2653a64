// Timestamp association: nearest neighbour within a tolerance (evo's rule, one estimate per
// ground-truth pose) checked against a brute-force search, and ground-truth interpolation
// checked against a trajectory known in closed form.
#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

#include "dvio/eval/association.hpp"
#include "eval_test_util.hpp"

namespace dvio::eval {
namespace {

std::vector<StampedPose> stamps(const std::vector<double>& t) {
  std::vector<StampedPose> v;
  for (double x : t) v.push_back(test::truePose(x));
  return v;
}

TEST(Association, IdenticalStampsPairOneToOne) {
  const auto gt = test::makeTrajectory(10.0, 20.0);
  const auto pairs = associate(gt, gt);
  ASSERT_EQ(pairs.size(), gt.size());
  for (std::size_t i = 0; i < gt.size(); ++i) {
    EXPECT_EQ(pairs[i].gt.t, gt[i].t);
    EXPECT_EQ(pairs[i].est_index, i);
  }
}

TEST(Association, JitteredStampsFindTheirGroundTruthSample) {
  // gt at 100 Hz; estimates at ~15 Hz with ±4 ms jitter (less than half the 10 ms gt period), so
  // the nearest ground-truth stamp is the estimate's stamp rounded to 0.01 s.
  const auto gt = test::makeTrajectory(60.0, 100.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter(-0.004, 0.004);
  std::vector<double> t;
  for (int i = 0; i < 900; ++i) t.push_back(0.01 * std::round(100.0 * i / 15.0) + jitter(rng));
  // keep strictly inside the gt span and increasing
  t.front() = std::abs(t.front());
  const auto est = stamps(t);
  const auto pairs = associate(gt, est);
  ASSERT_EQ(pairs.size(), est.size());
  for (const auto& p : pairs) {
    EXPECT_NEAR(p.gt.t, 0.01 * std::round(100.0 * p.t), 1e-9);
    EXPECT_LE(std::abs(p.gt.t - p.t), 0.004 + 1e-12);
  }
}

// O(n m) reference: nearest gt within tol for every estimate, then each gt keeps its closest
// claimant (the first one on a tie).
std::vector<std::pair<std::size_t, std::size_t>> bruteForce(const std::vector<double>& gt,
                                                            const std::vector<double>& est, double tol) {
  std::vector<long> claim(est.size(), -1);
  for (std::size_t i = 0; i < est.size(); ++i) {
    double best = 1e300;
    for (std::size_t j = 0; j < gt.size(); ++j)
      if (std::abs(gt[j] - est[i]) < best) {
        best = std::abs(gt[j] - est[i]);
        claim[i] = static_cast<long>(j);
      }
    if (best > tol) claim[i] = -1;
  }
  std::vector<std::pair<std::size_t, std::size_t>> out;
  for (std::size_t j = 0; j < gt.size(); ++j) {
    long winner = -1;
    for (std::size_t i = 0; i < est.size(); ++i)
      if (claim[i] == static_cast<long>(j) &&
          (winner < 0 || std::abs(gt[j] - est[i]) < std::abs(gt[j] - est[static_cast<std::size_t>(winner)])))
        winner = static_cast<long>(i);
    if (winner >= 0) out.emplace_back(static_cast<std::size_t>(winner), j);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(Association, MatchesBruteForceOnIrregularStamps) {
  std::mt19937 rng(12);
  std::exponential_distribution<double> gap_gt(8.0), gap_est(12.0);
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<double> tg, te;
    double a = 0.0, b = 0.05;
    for (int i = 0; i < 300; ++i) tg.push_back(a += gap_gt(rng) + 1e-4);
    for (int i = 0; i < 400; ++i) te.push_back(b += gap_est(rng) + 1e-4);
    const double tol = 0.02 + 0.01 * trial;
    AssociationOptions opt;
    opt.max_dt = tol;
    const auto pairs = associate(stamps(tg), stamps(te), opt);
    const auto ref = bruteForce(tg, te, tol);
    ASSERT_EQ(pairs.size(), ref.size()) << "trial " << trial;
    for (std::size_t k = 0; k < ref.size(); ++k) {
      EXPECT_EQ(pairs[k].est_index, ref[k].first);
      EXPECT_EQ(pairs[k].gt.t, tg[ref[k].second]);
    }
  }
}

TEST(Association, ToleranceIsRespected) {
  const auto gt = stamps({0.0, 1.0, 2.0, 3.0});
  AssociationOptions opt;
  opt.max_dt = 0.02;
  EXPECT_TRUE(associate(gt, stamps({0.05, 1.05, 2.05}), opt).empty());
  const auto pairs = associate(gt, stamps({0.02, 1.03, 1.99}), opt);
  ASSERT_EQ(pairs.size(), 2u);  // 0.02 is on the tolerance, 1.03 beyond it
  EXPECT_EQ(pairs[0].gt.t, 0.0);
  EXPECT_EQ(pairs[1].gt.t, 2.0);
}

TEST(Association, OneEstimatePerGroundTruthPose) {
  // Three estimates near the same gt stamp: only the nearest one is kept.
  const auto gt = stamps({0.0, 1.0});
  const auto pairs = associate(gt, stamps({0.99, 0.995, 1.008}));
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].est_index, 1u);
  EXPECT_EQ(pairs[0].gt.t, 1.0);
}

TEST(Association, InterpolationReproducesAClosedFormTrajectory) {
  // Constant velocity and constant rotation rate about a fixed axis: linear interpolation and
  // slerp between 10 Hz samples are exact.
  const Vec3 v(0.3, -0.2, 0.05), axis = Vec3(0.2, 0.3, 0.9).normalized();
  auto pose = [&](double t) {
    StampedPose s;
    s.t = t;
    s.p = Vec3(1, 2, 3) + v * t;
    s.q = Quat(Eigen::AngleAxisd(0.2 * t, axis));
    return s;
  };
  std::vector<StampedPose> gt, est;
  for (int i = 0; i <= 100; ++i) gt.push_back(pose(0.1 * i));
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(0.0, 0.1);
  for (int i = 0; i < 99; ++i) est.push_back(pose(0.1 * i + u(rng)));
  AssociationOptions opt;
  opt.interpolate = true;
  const auto pairs = associate(gt, est, opt);
  ASSERT_EQ(pairs.size(), est.size());
  for (const auto& p : pairs) {
    const StampedPose truth = pose(p.t);
    EXPECT_NEAR(p.gt.t, p.t, 0.0);
    EXPECT_LT((p.gt.p - truth.p).norm(), 1e-12);
    EXPECT_LT(test::rotationAngle(p.gt.q.toRotationMatrix().transpose() * truth.q.toRotationMatrix()), 1e-9);
  }
  // Without interpolation most estimates are farther than 0.02 s from a 10 Hz sample.
  EXPECT_LT(associate(gt, est).size(), est.size());
}

TEST(Association, InterpolationDoesNotBridgeLongGaps) {
  const auto gt = stamps({0.0, 0.1, 5.0, 5.1});
  AssociationOptions opt;
  opt.interpolate = true;
  opt.max_interpolation_gap = 1.0;
  const auto pairs = associate(gt, stamps({0.05, 2.5, 4.99}), opt);
  ASSERT_EQ(pairs.size(), 2u);  // 2.5 s lies in a 4.9 s gap; 4.99 falls back to the nearest (5.0)
  EXPECT_EQ(pairs[0].t, 0.05);
  EXPECT_EQ(pairs[1].gt.t, 5.0);
}

TEST(Association, RejectsUnsortedInput) {
  const auto ok = stamps({0.0, 1.0});
  const auto bad = stamps({1.0, 0.5});
  EXPECT_THROW(associate(bad, ok), std::invalid_argument);
  EXPECT_THROW(associate(ok, bad), std::invalid_argument);
  EXPECT_TRUE(associate({}, ok).empty());
}

}  // namespace
}  // namespace dvio::eval
