// Real anatomy: sphere fits of the femoral head (gait2392 femur_r) and the humeral head
// (arm26 humerus) land within 1.5 mm of OpenSim's joint centres (the body origins).
// The head vertices are picked geometrically, without using the known answer:
//   1. seed: the vertex furthest along the head's known anatomical direction in the body frame
//      (femur: medial = -Z and superior = +Y, direction (0, 1, -1); humerus: superior +Y);
//   2. take every vertex within 30 mm of the seed and fit a sphere;
//   3. three times: keep the vertices within 2 mm of the fitted sphere and within 75 degrees of
//      the seed's direction seen from the fitted centre (the articular cap, not the neck), refit.
#include "test_util.hpp"

#include <fmt/format.h>

namespace {

// The shared data folder: $OSTEON_SHARED_DATA, else ../shared/data next to the source tree
// (as configured), else /work/shared/data. Tests skip with a message when none has the file.
std::filesystem::path data(const std::string& name) {
  std::vector<std::filesystem::path> roots;
  if (const char* env = std::getenv("OSTEON_SHARED_DATA")) roots.emplace_back(env);
  roots.emplace_back(OSTEON_SHARED_DATA);
  roots.emplace_back("/work/shared/data");
  for (const auto& r : roots)
    if (std::filesystem::exists(r / "opensim" / name)) return r / "opensim" / name;
  return roots.front() / "opensim" / name;
}

osteon::SphereFit fit_head(const osteon::Mesh& m, glm::dvec3 direction, std::size_t& picked) {
  direction = glm::normalize(direction);
  std::size_t seed = 0;
  for (std::size_t i = 1; i < m.vertices.size(); ++i)
    if (glm::dot(m.vertices[i], direction) > glm::dot(m.vertices[seed], direction)) seed = i;
  const glm::dvec3 s = m.vertices[seed];
  std::vector<std::uint32_t> idx;
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    if (glm::length(m.vertices[i] - s) < 0.030) idx.push_back(static_cast<std::uint32_t>(i));
  auto fit = osteon::fit_sphere(m.vertices, idx);
  EXPECT_TRUE(fit);
  for (int round = 0; round < 3 && fit; ++round) {
    const glm::dvec3 axis = glm::normalize(s - fit->centre);
    idx.clear();
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      const glm::dvec3 d = m.vertices[i] - fit->centre;
      if (std::abs(glm::length(d) - fit->radius) < 0.002 && osteon::test::angle_deg(d, axis) < 75.0)
        idx.push_back(static_cast<std::uint32_t>(i));
    }
    fit = osteon::fit_sphere(m.vertices, idx);
    EXPECT_TRUE(fit);
  }
  picked = idx.size();
  return fit ? *fit : osteon::SphereFit{};
}

TEST(OpenSim, FemoralHeadSphereFitLandsOnTheHipJointCentre) {
  if (!std::filesystem::exists(data("femur_r.obj"))) GTEST_SKIP() << "no " << data("femur_r.obj") << " (../shared absent)";
  auto m = osteon::load_mesh(data("femur_r.obj"));
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_EQ(m->vertices.size(), 456u);
  std::size_t picked = 0;
  const auto fit = fit_head(*m, {0.0, 1.0, -1.0}, picked);
  const double err_mm = 1000.0 * glm::length(fit.centre);  // OpenSim: hip centre = femur origin
  fmt::print("[opensim] femur_r head: {} vertices, radius {:.2f} mm, rms {:.3f} mm, cap {:.0f} deg, {:.3f} mm "
             "from the hip joint centre\n",
             picked, 1000 * fit.radius, 1000 * fit.rms, fit.cap_half_angle_deg, err_mm);
  EXPECT_GE(picked, 20u);
  EXPECT_LT(err_mm, 1.5);
  EXPECT_NEAR(fit.radius, 0.0233, 0.002);
}

TEST(OpenSim, HumeralHeadSphereFitLandsOnTheGlenohumeralCentre) {
  if (!std::filesystem::exists(data("arm_r_humerus.obj"))) GTEST_SKIP() << "no " << data("arm_r_humerus.obj") << " (../shared absent)";
  auto m = osteon::load_mesh(data("arm_r_humerus.obj"));
  ASSERT_TRUE(m) << m.error().message;
  std::size_t picked = 0;
  const auto fit = fit_head(*m, {0.0, 1.0, 0.0}, picked);
  const double err_mm = 1000.0 * glm::length(fit.centre);
  fmt::print("[opensim] arm26 humerus head: {} vertices, radius {:.2f} mm, rms {:.3f} mm, cap {:.0f} deg, {:.3f} mm "
             "from the glenohumeral centre\n",
             picked, 1000 * fit.radius, 1000 * fit.rms, fit.cap_half_angle_deg, err_mm);
  EXPECT_GE(picked, 20u);
  EXPECT_LT(err_mm, 1.5);
  EXPECT_NEAR(fit.radius, 0.0233, 0.003);
}

TEST(OpenSim, FemurFramesThroughAManifestAndRecipe) {
  // The whole pipeline on real anatomy: a manifest over femur_r.obj with geometric labels
  // (head cap as above, condyles as the lowest vertices split medial/lateral by Z) and a
  // one-bone recipe. The thigh's Y must point from the hip to the knee centre given by OpenSim.
  if (!std::filesystem::exists(data("femur_r.obj"))) GTEST_SKIP() << "../shared absent";
  auto m = osteon::load_mesh(data("femur_r.obj"));
  ASSERT_TRUE(m);
  std::size_t picked = 0;
  const auto head = fit_head(*m, {0.0, 1.0, -1.0}, picked);
  osteon::Anatomy a;
  a.source = "femur_r";
  a.mesh = *m;
  for (std::size_t i = 0; i < m->vertices.size(); ++i) {
    const glm::dvec3 d = m->vertices[i] - head.centre;
    const auto v = static_cast<std::uint32_t>(i);
    if (std::abs(glm::length(d) - head.radius) < 0.002 && glm::length(m->vertices[i]) < 0.04) a.regions["femur_head_r"].push_back(v);
    if (m->vertices[i].y < -0.38) {  // the distal condyles
      a.regions[m->vertices[i].z < 0.0 ? "femur_condyle_medial_r" : "femur_condyle_lateral_r"].push_back(v);
    }
  }
  ASSERT_TRUE(osteon::validate_regions(a));
  auto recipe = osteon::parse_recipe(R"({"format": "osteon-recipe/1", "bones": [
      {"name": "thigh_r", "parent": null, "side": "right",
       "centre": {"sphere_fit": ["femur_head_r"]},
       "primary": {"axis": "y", "to": {"barycentre": ["femur_condyle_medial_r", "femur_condyle_lateral_r"]}},
       "secondary": {"axis": "x", "from": ["femur_condyle_medial_r"], "to": ["femur_condyle_lateral_r"],
                     "on_right": "reverse"},
       "cross": "z"}]})", "thigh.json");
  ASSERT_TRUE(recipe) << recipe.error().message;
  auto f = osteon::compute_frames(a, *recipe);
  ASSERT_TRUE(f) << f.error().message;
  const auto& t = (*f)[0];
  EXPECT_LT(1000.0 * glm::length(t.frame.centre), 1.5);
  const glm::dvec3 knee(-0.0045, -0.3958, 0.0);
  EXPECT_LT(osteon::test::angle_deg(t.frame.y, knee - t.frame.centre), 3.0);
  // Right side: X from lateral (+Z in OpenSim's right femur) to medial, i.e. towards -Z.
  EXPECT_LT(t.frame.x.z, -0.9);
  EXPECT_LT(osteon::orthonormality_error(t.frame), 1e-12);
}

}  // namespace
