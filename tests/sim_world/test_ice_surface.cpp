// IceSurface: ray casts against analytic expectations (flat ice = ray-plane distance, holes = water
// level or wall), first-crossing property by brute force, gradient by central differences, height
// bounds, texture determinism and the effect of each texture layer.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dvio/error.hpp"
#include "dvio/sim/ice_surface.hpp"

namespace {

using dvio::Vec3;
using dvio::sim::Hole;
using dvio::sim::IceSurface;
using dvio::sim::IceSurfaceParams;

IceSurfaceParams smallTexture(IceSurfaceParams p = {}) {
  p.texture_size = 256;  // the texture does not matter here: keep construction fast
  return p;
}

IceSurfaceParams flat() {
  IceSurfaceParams p = smallTexture();
  p.undulation_amplitude = 0.0;
  p.roughness_amplitude = 0.0;
  return p;
}

Vec3 randomUpDir(std::mt19937_64& rng, double min_z) {
  std::uniform_real_distribution<double> U(-1.0, 1.0), Z(min_z, 1.0);
  const double z = Z(rng), a = 3.141592653589793 * U(rng), s = std::sqrt(1.0 - z * z);
  return {s * std::cos(a), s * std::sin(a), z};
}

}  // namespace

TEST(IceSurface, FlatCastEqualsRayPlaneDistance) {
  const IceSurfaceParams p = flat();
  const IceSurface ice(p);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> X(-20.0, 20.0), Z(-3.0, 1.2);
  for (int k = 0; k < 500; ++k) {
    const Vec3 o(X(rng), X(rng), Z(rng));
    const Vec3 d = randomUpDir(rng, 0.05);
    const double expected = (p.mean_z - o.z()) / d.z();
    const auto hit = ice.cast(o, d, 1e3);
    ASSERT_TRUE(hit.has_value()) << "ray " << k;
    EXPECT_NEAR(hit->range, expected, 1e-6);
    EXPECT_NEAR((hit->point - (o + expected * d)).norm(), 0.0, 1e-6);
    EXPECT_FALSE(hit->hole);
  }
}

TEST(IceSurface, CastRespectsMaxRangeAndDirection) {
  const IceSurface ice(flat());
  EXPECT_FALSE(ice.cast(Vec3(0, 0, 0), Vec3(0, 0, 1), 1.4).has_value());  // ice at 1.5 m
  EXPECT_TRUE(ice.cast(Vec3(0, 0, 0), Vec3(0, 0, 1), 1.6).has_value());
  EXPECT_FALSE(ice.cast(Vec3(0, 0, 0), Vec3(1, 0, 0), 100.0).has_value());   // horizontal
  EXPECT_FALSE(ice.cast(Vec3(0, 0, 0), Vec3(0, 0, -1), 100.0).has_value());  // down
  EXPECT_FALSE(ice.cast(Vec3(0, 0, 1.6), Vec3(0, 0, 1), 100.0).has_value());  // inside the ice
}

TEST(IceSurface, BeamUnderHoleReturnsWaterLevelRange) {
  IceSurfaceParams p = flat();
  p.holes = IceSurface::transectHoles(0.0, 0.0, 40.0, 10.0, 0.1);
  ASSERT_EQ(p.holes.size(), 5u);
  const IceSurface ice(p);
  EXPECT_TRUE(ice.inHole(0.45, -0.45));
  EXPECT_FALSE(ice.inHole(0.55, 0.0));
  EXPECT_TRUE(ice.inHole(20.05, 0.05));
  EXPECT_FALSE(ice.inHole(20.08, 0.08));  // outside the 0.1 m radius, inside its bounding square

  // Straight up under the deployment hole: the water surface in the hole.
  auto hit = ice.cast(Vec3(0.1, -0.2, 0.0), Vec3(0, 0, 1));
  ASSERT_TRUE(hit.has_value());
  EXPECT_TRUE(hit->hole);
  EXPECT_NEAR(hit->range, p.water_level_z, 1e-9);

  // A 25-degree (Janus) beam under a drilled hole, crossing the underside inside it.
  const double a = 25.0 * 3.141592653589793 / 180.0;
  const Vec3 d(std::sin(a), 0.0, std::cos(a));
  const Vec3 o(10.0 - 0.3 * std::tan(a), 0.0, p.mean_z - 0.3);  // crosses z = mean_z at x = 10
  hit = ice.cast(o, d);
  ASSERT_TRUE(hit.has_value());
  EXPECT_TRUE(hit->hole);
  // Water level 0.3 m higher: x there = 10 + 0.3 tan(a) = 10.14 > radius: the wall is hit first.
  const double t_wall = (10.1 - o.x()) / d.x();
  EXPECT_NEAR(hit->range, t_wall, 1e-9);
  EXPECT_NEAR(std::hypot(hit->point.x() - 10.0, hit->point.y()), 0.1, 1e-9);

  // Same beam under the square hole: it reaches the water surface inside the 1 m hole.
  const Vec3 o2(-0.3 * std::tan(a), 0.0, p.mean_z - 0.3);
  hit = ice.cast(o2, d);
  ASSERT_TRUE(hit.has_value());
  EXPECT_TRUE(hit->hole);
  EXPECT_NEAR(hit->range, (p.water_level_z - o2.z()) / d.z(), 1e-9);

  // The wall of the square hole: from (0.3, 0, 1.4) at 45 degrees the ray crosses z = 1.5 at
  // x = 0.4 (in the hole) and leaves it at x = 0.5, z = 1.6 < water level.
  hit = ice.cast(Vec3(0.3, 0.0, 1.4), Vec3(1, 0, 1).normalized());
  ASSERT_TRUE(hit.has_value());
  EXPECT_TRUE(hit->hole);
  EXPECT_NEAR(hit->range, 0.2 * std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(hit->point.z(), 1.6, 1e-9);

  // Beside a drilled hole the beam reaches the ice: no outlier.
  hit = ice.cast(Vec3(10.0, 0.0, 0.0), d);
  ASSERT_TRUE(hit.has_value());
  EXPECT_FALSE(hit->hole);
  EXPECT_NEAR(hit->range, p.mean_z / std::cos(a), 1e-9);
}

TEST(IceSurface, RoughCastLandsOnSurfaceAtTheFirstCrossing) {
  IceSurfaceParams p = smallTexture();
  p.roughness_amplitude = 0.06;  // rougher than the default to stress the march
  const IceSurface ice(p);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> X(-30.0, 30.0), Z(-1.5, 1.0), Zg(1.0, 1.15);
  int hits = 0;
  for (int k = 0; k < 120; ++k) {
    const bool grazing = k % 3 == 0;
    const Vec3 o(X(rng), X(rng), grazing ? Zg(rng) : Z(rng));
    const Vec3 d = grazing ? randomUpDir(rng, 0.02) : randomUpDir(rng, 0.3);
    const double max_range = 30.0;
    const auto hit = ice.cast(o, d, max_range);
    // Brute force, independent of the march: sample the ray every 0.5 mm up to the hit (or the
    // range limit) — it must stay under the ice.
    const double end = hit ? hit->range - 1e-4 : max_range;
    for (double t = 0.0; t < end; t += 5e-4) {
      const Vec3 q = o + t * d;
      ASSERT_LT(q.z(), ice.iceZ(q.x(), q.y())) << "ray " << k << " skipped a crossing at t = " << t;
    }
    if (!hit) continue;
    ++hits;
    EXPECT_FALSE(hit->hole);
    EXPECT_NEAR((hit->point - (o + hit->range * d)).norm(), 0.0, 1e-9);
    EXPECT_LT(std::abs(hit->point.z() - ice.iceZ(hit->point.x(), hit->point.y())), 1e-6) << "ray " << k;
  }
  EXPECT_GT(hits, 90);
}

TEST(IceSurface, GradientMatchesCentralDifferences) {
  const IceSurface ice(smallTexture());
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> X(-50.0, 50.0);
  const double h = 1e-6;
  for (int k = 0; k < 300; ++k) {
    const double x = X(rng), y = X(rng);
    const Eigen::Vector2d g = ice.iceGradient(x, y);
    const double gx = (ice.iceZ(x + h, y) - ice.iceZ(x - h, y)) / (2 * h);
    const double gy = (ice.iceZ(x, y + h) - ice.iceZ(x, y - h)) / (2 * h);
    EXPECT_NEAR(g.x(), gx, 1e-7);
    EXPECT_NEAR(g.y(), gy, 1e-7);
  }
}

TEST(IceSurface, HeightWithinItsBoundsAndAmplitudesTakeEffect) {
  IceSurfaceParams p = smallTexture();
  p.mean_z = 2.0;  // nothing may assume the default
  const IceSurface ice(p);
  EXPECT_DOUBLE_EQ(ice.minZ(), 2.0 - p.undulation_amplitude - p.roughness_amplitude);
  EXPECT_DOUBLE_EQ(ice.maxZ(), 2.0 + p.undulation_amplitude + p.roughness_amplitude);
  double lo = 1e9, hi = -1e9, sum = 0.0;
  int n = 0;
  for (double x = -60.0; x <= 60.0; x += 0.13)
    for (double y = -20.0; y <= 20.0; y += 0.17) {
      const double z = ice.iceZ(x, y);
      lo = std::min(lo, z);
      hi = std::max(hi, z);
      sum += z;
      ++n;
    }
  EXPECT_GE(lo, ice.minZ());
  EXPECT_LE(hi, ice.maxZ());
  EXPECT_GT(hi - lo, 0.8 * (ice.maxZ() - ice.minZ()));  // the undulation is really there
  EXPECT_NEAR(sum / n, 2.0, 0.05);

  // Roughness alone: bounded by its amplitude, with a clearly nonzero spread.
  p.undulation_amplitude = 0.0;
  const IceSurface rough(p);
  lo = 1e9, hi = -1e9;
  for (double x = 0.0; x <= 10.0; x += 0.011)
    for (double y = 0.0; y <= 3.0; y += 0.013) {
      const double z = rough.iceZ(x, y) - 2.0;
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
  EXPECT_GE(lo, -p.roughness_amplitude);
  EXPECT_LE(hi, p.roughness_amplitude);
  EXPECT_GT(hi - lo, 0.8 * p.roughness_amplitude);
}

TEST(IceSurface, SameSeedSameWorldOtherSeedDifferent) {
  IceSurfaceParams p = smallTexture();
  const IceSurface a(p), b(p);
  p.seed = 2;
  const IceSurface c(p);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> X(-40.0, 40.0);
  int differ_z = 0, differ_albedo = 0;
  for (int k = 0; k < 1000; ++k) {
    const double x = X(rng), y = X(rng);
    ASSERT_EQ(a.iceZ(x, y), b.iceZ(x, y));
    ASSERT_EQ(a.albedo(x, y), b.albedo(x, y));
    differ_z += a.iceZ(x, y) != c.iceZ(x, y);
    differ_albedo += a.albedo(x, y) != c.albedo(x, y);
  }
  EXPECT_GT(differ_z, 990);
  EXPECT_GT(differ_albedo, 900);
}

TEST(IceSurface, AlbedoInUnitRangeWithDarkHoles) {
  IceSurfaceParams p = smallTexture();
  p.holes = IceSurface::transectHoles(0.0, 0.0, 20.0);
  const IceSurface ice(p);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> X(-20.0, 20.0);
  double sum = 0.0, sum2 = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const float a = ice.albedo(X(rng), X(rng));
    ASSERT_GE(a, 0.0f);
    ASSERT_LE(a, 1.0f);
    sum += a;
    sum2 += a * a;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_GT(mean, 0.3);  // bright enough to be lit
  EXPECT_LT(mean, 0.8);
  EXPECT_GT(sd, 0.05);  // textured, not flat
  EXPECT_FLOAT_EQ(ice.albedo(0.2, 0.3), static_cast<float>(p.hole_albedo));
  EXPECT_FLOAT_EQ(ice.albedo(10.0, 0.05), static_cast<float>(p.hole_albedo));
}

TEST(IceSurface, CracksOnlyDarkenAndBubblesChangeTheTexture) {
  // The texture layers draw from one stream in order (mottling, bubbles, cracks): changing the
  // crack density keeps mottling and bubbles identical, so the difference is the cracks alone.
  IceSurfaceParams p = smallTexture();
  p.crack_density = 0.0;
  const IceSurface none(p);
  p.crack_density = 20.0;
  const IceSurface cracked(p);
  int darker = 0, n = 0;
  for (double x = 0.0; x < 1.0; x += 0.0017)
    for (double y = 0.0; y < 1.0; y += 0.0019) {
      const float a0 = none.albedo(x, y), a1 = cracked.albedo(x, y);
      ASSERT_LE(a1, a0 + 1e-6f);
      darker += a1 < a0 - 0.05f;
      ++n;
    }
  EXPECT_GT(darker, n / 200);  // thin lines: a small but real fraction of the area

  p.crack_density = 0.0;
  p.bubble_density = 0.0;
  const IceSurface clear(p);
  int brighter = 0, darker_b = 0;
  for (double x = 0.0; x < 1.0; x += 0.0017)
    for (double y = 0.0; y < 1.0; y += 0.0019) {
      const float d = none.albedo(x, y) - clear.albedo(x, y);
      brighter += d > 0.05f;
      darker_b += d < -0.05f;
    }
  EXPECT_GT(brighter, 0);  // bright bubbles ...
  EXPECT_GT(darker_b, 0);  // ... and dark ones
  EXPECT_GT(brighter, darker_b);
}

TEST(IceSurface, MarkerPaintsItsAlbedo) {
  IceSurfaceParams p = smallTexture();
  p.markers.push_back({3.0, -1.0, 0.05, 0.002, 0.9});
  const IceSurface ice(p);
  EXPECT_FLOAT_EQ(ice.albedo(3.0, -1.0), 0.9f);
  EXPECT_FLOAT_EQ(ice.albedo(3.04, -1.0), 0.9f);
  p.markers.clear();
  const IceSurface plain(p);
  EXPECT_EQ(ice.albedo(3.1, -1.0), plain.albedo(3.1, -1.0));
  EXPECT_EQ(ice.iceZ(3.0, -1.0), plain.iceZ(3.0, -1.0));
}

TEST(IceSurface, InvalidParametersNameTheField) {
  const auto expectError = [](IceSurfaceParams p, const std::string& field) {
    try {
      IceSurface ice(p);
      ADD_FAILURE() << "no error for " << field;
    } catch (const dvio::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  IceSurfaceParams p = smallTexture();
  p.roughness_wavelength = -1.0;
  expectError(p, "roughness_wavelength");
  p = smallTexture();
  p.texture_size = 100;
  expectError(p, "texture_size");
  p = smallTexture();
  p.holes.push_back(Hole{0.0, 0.0, 0.0, 0.5, false});
  expectError(p, "holes[].half_x");
  p = smallTexture();
  p.undulation_amplitude = std::nan("");
  expectError(p, "undulation_amplitude");
}
