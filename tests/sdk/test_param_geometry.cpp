// dvio/param_geometry.hpp: the optional quaternion and 3-vector parameters shared by plugins
// (empty list: the fallback; otherwise the right length, finite, a quaternion of non-zero norm,
// normalized), each error naming file, line and key through Params::invalid.
#include "dvio/param_geometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dvio/error.hpp"

namespace {

using dvio::Params;
using dvio::Quat;
using dvio::Vec3;

/// Params of instance "dvl" (prefix plugins.dvl) with `name` given at cfg.yaml:7.
Params withList(const std::string& name, const std::vector<double>& v) {
  Params p("dvl", "plugins.dvl");
  p.setSectionWhere("cfg.yaml:5");
  p.set(name, v, true, "cfg.yaml:7");
  return p;
}

std::string errorOf(const Params& p, bool quaternion) {
  try {
    if (quaternion)
      dvio::quaternionParam(p, "q", Quat::Identity());
    else
      dvio::vec3Param(p, "t", Vec3::Zero(), "m");
  } catch (const dvio::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ParamGeometry, EmptyListGivesTheFallback) {
  const Quat fq(std::cos(0.3), 0.0, 0.0, std::sin(0.3));
  const Vec3 ft(0.1, -0.2, 0.3);
  Params p("dvl", "plugins.dvl");
  p.set("q", std::vector<double>{}, false);
  p.set("t", std::vector<double>{}, false);
  EXPECT_TRUE(dvio::quaternionParam(p, "q", fq).isApprox(fq));
  EXPECT_EQ(dvio::vec3Param(p, "t", ft), ft);
}

TEST(ParamGeometry, QuaternionIsXyzwAndNormalized) {
  // x, y, z, w = 0, 0, 2, 2: 90 degrees about z, given at twice unit norm.
  const Quat q = dvio::quaternionParam(withList("q", {0.0, 0.0, 2.0, 2.0}), "q", Quat::Identity());
  EXPECT_NEAR(q.norm(), 1.0, 1e-15);
  EXPECT_NEAR(q.w(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(q.z(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(q.x(), 0.0, 1e-15);
  const Vec3 ex = q * Vec3::UnitX();
  EXPECT_NEAR((ex - Vec3::UnitY()).norm(), 0.0, 1e-12);
  EXPECT_EQ(dvio::vec3Param(withList("t", {1.0, 2.0, 3.0}), "t", Vec3::Zero()), Vec3(1.0, 2.0, 3.0));
}

TEST(ParamGeometry, WrongLengthNamesFileLineAndKey) {
  EXPECT_EQ(errorOf(withList("q", {0.0, 0.0, 1.0}), true),
            "cfg.yaml:7: key 'plugins.dvl.q' needs 4 numbers (quaternion x, y, z, w) or an empty list, but has 3.");
  EXPECT_EQ(errorOf(withList("t", {0.1}), false),
            "cfg.yaml:7: key 'plugins.dvl.t' needs 3 numbers (x, y, z in m) or an empty list, but has 1.");
  const std::string e = errorOf(withList("q", {0.0, 0.0, 0.0, 1.0, 0.0}), true);
  EXPECT_NE(e.find("key 'plugins.dvl.q' needs 4 numbers"), std::string::npos) << e;
  EXPECT_NE(e.find("but has 5."), std::string::npos) << e;
}

TEST(ParamGeometry, ZeroOrNonFiniteIsRejected) {
  EXPECT_EQ(errorOf(withList("q", {0.0, 0.0, 0.0, 0.0}), true),
            "cfg.yaml:7: key 'plugins.dvl.q' is a quaternion of zero norm (it cannot be normalized).");
  const std::string e = errorOf(withList("q", {0.0, 0.0, NAN, 1.0}), true);
  EXPECT_EQ(e.rfind("cfg.yaml:7: key 'plugins.dvl.q' must hold finite numbers only", 0), 0u) << e;
  const std::string e2 = errorOf(withList("t", {0.0, INFINITY, 0.0}), false);
  EXPECT_EQ(e2.rfind("cfg.yaml:7: key 'plugins.dvl.t' must hold finite numbers only (found inf).", 0), 0u) << e2;
}

}  // namespace
