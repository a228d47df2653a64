// Timestamp association: nearest neighbour within a tolerance (evo's rule, one estimate per
// ground-truth pose) checked against a brute-force search; ground-truth interpolation, and the
// estimate interpolated at a sparser reference's stamps (issue 26), checked against trajectories
// known in closed form.
#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

#include "dvio/error.hpp"
#include "dvio/eval/association.hpp"
#include "dvio/eval/evaluate.hpp"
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
    opt.max_interpolation_gap = 0.0;  // the nearest rule alone (this reference is the sparser one)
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

// ------------------------------------------------------------------ a reference sparser than the estimate
// Constant velocity and rotation rate: linear interpolation and slerp are exact, so an estimate
// interpolated at the reference's stamps equals the reference there.
StampedPose constantVelocity(double t) {
  StampedPose s;
  s.t = t;
  s.p = Vec3(-2.0, 1.0, 0.5) + Vec3(1.8, 0.4, -0.05) * t;
  s.q = Quat(Eigen::AngleAxisd(0.01 * t, Vec3(0.1, 0.2, 1.0).normalized()));
  return s;
}

/// A reference at 1 Hz with A-KIT's step (1.0025 s), starting at t0, n poses.
std::vector<StampedPose> sparseReference(double t0, int n, const Vec3& offset = Vec3::Zero()) {
  std::vector<StampedPose> v;
  for (int k = 0; k < n; ++k) {
    StampedPose s = constantVelocity(t0 + 1.0025 * k);
    s.p += offset;
    v.push_back(s);
  }
  return v;
}

/// The estimate at 10 Hz from t0 to t1 (inclusive), optionally without [hole0, hole1).
std::vector<StampedPose> denseEstimate(double t0, double t1, double hole0 = 0.0, double hole1 = 0.0) {
  std::vector<StampedPose> v;
  for (int k = 0; t0 + 0.1 * k <= t1 + 1e-9; ++k) {
    const double t = t0 + 0.1 * k;
    if (t >= hole0 && t < hole1) continue;
    v.push_back(constantVelocity(t));
  }
  return v;
}

TEST(SparseReference, TheEstimateIsInterpolatedAtEveryReferenceStampExactly) {
  const auto gt = sparseReference(1000.37, 400);  // 1000.37 ... 1400.4 s
  const auto est = denseEstimate(1000.0, 1380.0);
  AssociationInfo info;
  const auto pairs = associate(gt, est, {}, &info);
  EXPECT_EQ(info.mode, AssociationMode::kInterpolateEstimate);
  EXPECT_NEAR(info.reference_period, 1.0025, 1e-9);
  EXPECT_NEAR(info.estimate_period, 0.1, 1e-9);
  EXPECT_NEAR(info.interpolation_gap, 3.0 * 1.0025, 1e-9);  // the default: 3 reference periods
  // Every reference stamp inside the estimate's span (1000.37 + 1.0025 k <= 1380): k = 0 .. 378.
  ASSERT_EQ(pairs.size(), 379u);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const PosePair& p = pairs[k];
    EXPECT_EQ(p.t, gt[k].t);
    EXPECT_EQ(p.gt.t, gt[k].t);
    EXPECT_TRUE(p.interpolated);
    EXPECT_LT((p.est.p - gt[k].p).norm(), 1e-9) << "t = " << p.t;
    EXPECT_LT(test::rotationAngle(p.est.q.toRotationMatrix().transpose() * gt[k].q.toRotationMatrix()), 1e-9);
    // The covariance used is that of the nearer of the two estimates (10 Hz from 1000.0 s).
    ASSERT_LT(p.est_index, est.size());
    EXPECT_LE(std::abs(est[p.est_index].t - p.t), 0.05 + 1e-9) << "t = " << p.t;
  }
  // The nearest rule at its 0.02 s default scores about 40 % of them (the 151 of 379).
  AssociationOptions nearest;
  nearest.max_interpolation_gap = 0.0;
  const auto np = associate(gt, est, nearest, &info);
  EXPECT_EQ(info.mode, AssociationMode::kNearest);
  EXPECT_LT(np.size(), 0.5 * 379);
  EXPECT_GT(np.size(), 0.3 * 379);
}

TEST(SparseReference, AKnownOffsetGivesAKnownRmse) {
  // The reference 0.3 m east and 0.4 m north of the estimate: every scored pose is 0.5 m off.
  const auto gt = sparseReference(10.2, 100, Vec3(0.3, 0.4, 0.0));  // to 109.45 s
  const auto est = denseEstimate(10.0, 109.5);
  EvalOptions o;
  o.align = AlignMode::kNone;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_EQ(r.association.mode, AssociationMode::kInterpolateEstimate);
  EXPECT_EQ(r.n_pairs, 100u);
  EXPECT_EQ(r.n_interpolated, 100u);
  EXPECT_NEAR(r.rmse_3d, 0.5, 1e-9);
  EXPECT_NEAR(r.rmse_x, 0.3, 1e-9);
  EXPECT_NEAR(r.rmse_y, 0.4, 1e-9);
  EXPECT_NEAR(r.rmse_z, 0.0, 1e-9);
  EXPECT_NEAR(r.max_3d, 0.5, 1e-9);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_NE(formatTable(r).find("estimate interpolated at the ground truth's stamps"), std::string::npos)
      << formatTable(r);
}

TEST(SparseReference, TheGapLimitDecidesWhatIsBridged) {
  // A 5 s hole in the estimate (50.0 to 55.0 s): wider than the default 3 reference periods, so
  // the reference stamps inside it are not scored; a 6 s limit bridges it (exactly, here).
  const auto gt = sparseReference(10.3, 100);  // to 109.5 s
  const auto est = denseEstimate(10.0, 105.0, 50.0, 55.0);
  std::size_t inside = 0;
  for (const auto& g : gt) inside += g.t > 49.9 && g.t < 55.0;
  ASSERT_EQ(inside, 5u);
  std::size_t in_span = 0;
  for (const auto& g : gt) in_span += g.t <= 105.0;
  AssociationInfo info;
  const auto pairs = associate(gt, est, {}, &info);
  EXPECT_EQ(pairs.size(), in_span - inside);
  for (const auto& p : pairs) EXPECT_FALSE(p.t > 49.9 && p.t < 55.0) << p.t;
  AssociationOptions wide;
  wide.max_interpolation_gap = 6.0;
  const auto bridged = associate(gt, est, wide, &info);
  EXPECT_DOUBLE_EQ(info.interpolation_gap, 6.0);
  ASSERT_EQ(bridged.size(), in_span);
  for (std::size_t k = 0; k < bridged.size(); ++k) EXPECT_LT((bridged[k].est.p - gt[k].p).norm(), 1e-9);
}

TEST(SparseReference, EqualRatesKeepTheNearestRuleAndADenseReferenceIsInterpolatedOnlyWhenAsked) {
  // 10 Hz against 10 Hz (stamps 3 ms apart): nearest, as evo pairs them.
  std::vector<StampedPose> gt, est;
  for (int k = 0; k < 300; ++k) {
    gt.push_back(constantVelocity(0.1 * k));
    est.push_back(constantVelocity(0.1 * k + 0.003));
  }
  AssociationInfo info;
  EXPECT_EQ(associate(gt, est, {}, &info).size(), 300u);
  EXPECT_EQ(info.mode, AssociationMode::kNearest);
  // A 100 Hz reference against the 10 Hz estimate: --interpolate interpolates the reference, the
  // gap limit being 3 of its periods by default (0.03 s).
  std::vector<StampedPose> dense;
  for (int k = 0; k < 3000; ++k)
    if (k < 1000 || k > 1004) dense.push_back(constantVelocity(0.01 * k));  // a 0.06 s hole at 10 s
  AssociationOptions interp;
  interp.interpolate = true;
  const auto pairs = associate(dense, est, interp, &info);
  EXPECT_EQ(info.mode, AssociationMode::kInterpolateReference);
  EXPECT_NEAR(info.interpolation_gap, 0.03, 1e-12);
  ASSERT_EQ(pairs.size(), 300u);
  for (const auto& p : pairs) {
    // Inside the hole the nearest sample (3 ms off, within 0.02 s) is taken instead.
    const bool in_hole = p.t > 9.99 && p.t < 10.05;
    EXPECT_EQ(p.interpolated, !in_hole) << p.t;
    if (!in_hole) {
      EXPECT_LT((p.gt.p - p.est.p).norm(), 1e-9);
    }
  }
}

TEST(SparseReference, StreamingGivesThePairsOfTheWholeVectors) {
  // Random stamps, both rules: pairs fed one estimate at a time equal those of associate().
  std::mt19937 rng(21);
  for (const double ref_rate : {1.0, 40.0}) {
    std::exponential_distribution<double> dg(ref_rate), de(10.0);
    std::vector<StampedPose> gt, est;
    double a = 0.0, b = 0.3;
    while (a < 200.0) gt.push_back(constantVelocity(a += dg(rng) + 1e-3));
    while (b < 190.0) est.push_back(constantVelocity(b += de(rng) + 1e-3));
    AssociationInfo info;
    const auto whole = associate(gt, est, {}, &info);
    std::size_t next = 0, pulled_max_ahead = 0;
    StreamingAssociator s({}, [&](StampedPose& p) {
      if (next >= gt.size()) return false;
      p = gt[next++];
      return true;
    });
    std::vector<PosePair> out;
    for (const auto& e : est) {
      s.add(e, out);
      // Never read further than one sample beyond the latest estimate (and the first steps).
      std::size_t beyond = 0;
      for (std::size_t k = 0; k < next; ++k) beyond += gt[k].t > e.t;
      pulled_max_ahead = std::max(pulled_max_ahead, beyond);
    }
    s.finish(out);
    EXPECT_LE(pulled_max_ahead, 1u) << ref_rate;
    EXPECT_EQ(next, gt.size());
    EXPECT_EQ(s.info().mode, info.mode);
    ASSERT_EQ(out.size(), whole.size()) << ref_rate;
    for (std::size_t k = 0; k < out.size(); ++k) {
      EXPECT_EQ(out[k].t, whole[k].t);
      EXPECT_EQ(out[k].est_index, whole[k].est_index);
    }
    EXPECT_EQ(info.mode, ref_rate < 5.0 ? AssociationMode::kInterpolateEstimate : AssociationMode::kNearest);
  }
}

TEST(SparseReference, GapOptionParses) {
  EXPECT_EQ(parseInterpolationGap("auto"), kAutoInterpolationGap);
  EXPECT_EQ(parseInterpolationGap("0"), 0.0);
  EXPECT_EQ(parseInterpolationGap("2.5"), 2.5);
  EXPECT_EQ(interpolationGapText(kAutoInterpolationGap), "auto");
  EXPECT_EQ(interpolationGapText(2.5), "2.5");
  for (const char* bad : {"", "-1", "x", "1s", "nan"}) {
    try {
      parseInterpolationGap(bad, "--max-interpolation-gap");
      ADD_FAILURE() << bad;
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find("--max-interpolation-gap '"), std::string::npos) << e.what();
    }
  }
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
