#include "test_util.hpp"

#include <osteon/anatomy/geometry.hpp>

#include <numbers>
#include <numeric>

namespace {

std::vector<glm::dvec3> cap_points(glm::dvec3 c, double r, double half_angle_deg, int n, double noise,
                                   std::uint32_t seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0), nz(-noise, noise);
  std::vector<glm::dvec3> p;
  const double cmin = std::cos(half_angle_deg * std::numbers::pi / 180.0);
  while (static_cast<int>(p.size()) < n) {
    const double z = cmin + (1.0 - cmin) * u(g);
    const double ph = 2 * std::numbers::pi * u(g);
    const double s = std::sqrt(1 - z * z);
    const glm::dvec3 d(s * std::cos(ph), s * std::sin(ph), z);
    p.push_back(c + (r + nz(g)) * d);
  }
  return p;
}

std::vector<std::uint32_t> all(std::size_t n) {
  std::vector<std::uint32_t> i(n);
  std::iota(i.begin(), i.end(), 0u);
  return i;
}

TEST(Geometry, BarycentreIsTheMeanAndKeepsPrecisionFarFromTheOrigin) {
  const std::vector<glm::dvec3> p = {{1e6 + 1, 0, 0}, {1e6 + 2, 0, 3}, {1e6 + 3, 6, 0}};
  const auto idx = all(3);
  const glm::dvec3 b = osteon::barycentre(p, idx);
  EXPECT_DOUBLE_EQ(b.x, 1e6 + 2);
  EXPECT_DOUBLE_EQ(b.y, 2.0);
  EXPECT_DOUBLE_EQ(b.z, 1.0);
}

TEST(Geometry, SphereFitIsExactOnPointsOnASphere) {
  const glm::dvec3 c(0.1, -0.2, 1.5);
  const auto p = cap_points(c, 0.0233, 100.0, 300, 0.0, 1);
  const auto idx = all(p.size());
  auto f = osteon::fit_sphere(p, idx);
  ASSERT_TRUE(f);
  osteon::test::expect_near_vec(f->centre, c, 1e-13);
  EXPECT_NEAR(f->radius, 0.0233, 1e-13);
  EXPECT_LT(f->rms, 1e-13);
  EXPECT_NEAR(f->cap_half_angle_deg, 100.0, 2.0);
  EXPECT_EQ(f->points, 300u);
}

TEST(Geometry, SphereFitIsGeometricNotAlgebraic) {
  // On a 40-degree cap with 0.3 mm radial noise the algebraic (Kasa) fit is biased; the
  // geometric refinement must reduce the sum of squared distances below the algebraic one.
  const glm::dvec3 c(0, 0, 0);
  const auto p = cap_points(c, 0.025, 40.0, 400, 0.0003, 2);
  const auto idx = all(p.size());
  auto f = osteon::fit_sphere(p, idx);
  ASSERT_TRUE(f);
  // Independent check: the residual sum is stationary at the optimum (gradient ~ 0).
  glm::dvec3 g(0.0);
  double gr = 0.0;
  for (const auto& q : p) {
    const glm::dvec3 d = q - f->centre;
    const double len = glm::length(d);
    const double res = len - f->radius;
    g += -res * d / len;
    gr += -res;
  }
  EXPECT_LT(glm::length(g), 1e-12);
  EXPECT_LT(std::abs(gr), 1e-12);
  EXPECT_LT(glm::length(f->centre - c), 0.003);
}

TEST(Geometry, SphereFitRefusesTooFewAndCoplanarPoints) {
  const std::vector<glm::dvec3> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_EQ(osteon::fit_sphere(three, all(3)).error(), osteon::SphereFitError::too_few_points);
  std::vector<glm::dvec3> plane;
  for (int i = 0; i < 20; ++i) plane.push_back({std::cos(i * 0.3), std::sin(i * 0.3), 2.0});
  EXPECT_EQ(osteon::fit_sphere(plane, all(plane.size())).error(), osteon::SphereFitError::coplanar);
  std::vector<glm::dvec3> line;
  for (int i = 0; i < 20; ++i) line.push_back({i * 1.0, i * 2.0, i * 3.0});
  EXPECT_EQ(osteon::fit_sphere(line, all(line.size())).error(), osteon::SphereFitError::coplanar);
}

TEST(Geometry, CapHalfAngleOfAHemisphereIsNinetyDegrees) {
  std::vector<glm::dvec3> p;
  for (int i = 0; i <= 20; ++i)
    for (int k = 0; k < 40; ++k) {
      const double th = (std::numbers::pi / 2) * i / 20.0, ph = 2 * std::numbers::pi * k / 40.0;
      p.push_back({std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)});
    }
  auto f = osteon::fit_sphere(p, all(p.size()));
  ASSERT_TRUE(f);
  EXPECT_NEAR(f->cap_half_angle_deg, 90.0, 1e-9);
}

TEST(Geometry, RobustSphereFitSetsAsideGrossOutliers) {
  const glm::dvec3 c(0.3, 0.9, -0.1);
  auto p = cap_points(c, 0.024, 110.0, 500, 0.0001, 3);
  std::mt19937_64 g(4);
  std::uniform_real_distribution<double> u(0.0, 0.05);
  for (std::size_t i = 0; i < p.size(); i += 5) p[i] += glm::dvec3(u(g), u(g), u(g));  // 20%, up to 5 cm
  const auto idx = all(p.size());
  auto plain = osteon::fit_sphere(p, idx);
  auto robust = osteon::fit_sphere_robust(p, idx);
  ASSERT_TRUE(plain);
  ASSERT_TRUE(robust);
  EXPECT_GT(glm::length(plain->centre - c), 0.003);  // the plain fit is dragged off
  EXPECT_LT(glm::length(robust->centre - c), 0.0002);
  EXPECT_NEAR(robust->radius, 0.024, 0.0002);
  EXPECT_GE(robust->outliers, 90u);
  EXPECT_LE(robust->outliers, 110u);
}

TEST(Geometry, SymmetricEigenvaluesOfAKnownMatrix) {
  const glm::dmat3 r = glm::mat3_cast(glm::normalize(glm::dquat(0.9, 0.1, -0.3, 0.2)));
  const glm::dmat3 d(glm::dvec3(3, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 2));
  const glm::dvec3 e = osteon::symmetric_eigenvalues(r * d * glm::transpose(r));
  EXPECT_NEAR(e.x, 1.0, 1e-13);
  EXPECT_NEAR(e.y, 2.0, 1e-13);
  EXPECT_NEAR(e.z, 3.0, 1e-13);
}

}  // namespace
