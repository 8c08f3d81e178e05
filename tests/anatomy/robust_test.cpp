// Robust mode against simulated misregistration: 20% of every region's vertices moved by up
// to 5 cm along each axis. Targets: centres within 1 mm and axes within 1 degree of the
// generator's analytic truth (the plain estimators are off by centimetres and degrees).
#include "analytic_frames.hpp"
#include "test_util.hpp"

#include <osteon/anatomy/robust.hpp>

#include <fmt/format.h>

#include <map>

namespace {
using osteon::test::analytic_frames;  // the ground truth (analytic_frames.hpp)

struct Errors {
  double centre_mm = 0.0;
  double axis_deg = 0.0;
};

// The worst bone's centre distance and axis angle to the truth; every bone must be there.
Errors worst(const std::vector<osteon::BoneFrame>& a, const std::map<std::string, osteon::Frame>& truth) {
  Errors e;
  EXPECT_EQ(a.size(), truth.size());
  for (const auto& b : a) {
    const auto it = truth.find(b.name);
    if (it == truth.end()) {
      ADD_FAILURE() << b.name << ": not in the truth";
      continue;
    }
    e.centre_mm = std::max(e.centre_mm, 1000.0 * glm::length(b.frame.centre - it->second.centre));
    for (auto m : {&osteon::Frame::x, &osteon::Frame::y, &osteon::Frame::z})
      e.axis_deg = std::max(e.axis_deg, osteon::test::angle_deg(b.frame.*m, it->second.*m));
  }
  return e;
}

class RobustMode : public ::testing::TestWithParam<osteon::MisregistrationMode> {};

TEST_P(RobustMode, MeetsTheTargetsWherePlainEstimatorsFail) {
  Errors plain_worst, robust_worst;
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    // The seed's regions only: simulate_misregistration draws region after region in name order,
    // so with-head.json's regions (ear_l, foot_*, ...) would change every later region's draws
    // and the figures measured here (README, "Robust mode").
    const auto sk = osteon::generate_skeleton(
        {.target_vertices = 24000, .jitter = 0.01, .seed = seed, .head_and_feet = false});
    const auto truth = analytic_frames(sk);
    osteon::Anatomy bad = sk.anatomy;
    const std::size_t moved = osteon::simulate_misregistration(
        bad, {.fraction = 0.2, .max_offset = 0.05, .mode = GetParam(), .seed = seed + 100});
    std::size_t labelled = 0;
    for (const auto& [name, idx] : bad.regions) labelled += idx.size();
    EXPECT_NEAR(static_cast<double>(moved), 0.2 * static_cast<double>(labelled), 0.01 * static_cast<double>(labelled));
    auto plain = osteon::compute_frames(bad, osteon::builtin_recipe());
    ASSERT_TRUE(plain) << plain.error().message;
    auto robust = osteon::compute_frames(bad, osteon::builtin_recipe(), {.robust = true});
    ASSERT_TRUE(robust) << robust.error().message;
    const Errors p = worst(*plain, truth), r = worst(*robust, truth);
    plain_worst.centre_mm = std::max(plain_worst.centre_mm, p.centre_mm);
    plain_worst.axis_deg = std::max(plain_worst.axis_deg, p.axis_deg);
    robust_worst.centre_mm = std::max(robust_worst.centre_mm, r.centre_mm);
    robust_worst.axis_deg = std::max(robust_worst.axis_deg, r.axis_deg);
    std::size_t repaired = 0, considered = 0;
    for (const auto& b : *robust) {
      repaired += b.repaired_vertices;
      considered += b.region_vertices;
      EXPECT_LT(osteon::orthonormality_error(b.frame), 1e-12);
    }
    // Most of the moved vertices are found; few clean ones are touched.
    EXPECT_GT(static_cast<double>(repaired), 0.15 * static_cast<double>(considered));
    EXPECT_LT(static_cast<double>(repaired), 0.25 * static_cast<double>(considered));
  }
  RecordProperty("plain_centre_mm", fmt::format("{:.3f}", plain_worst.centre_mm));
  RecordProperty("plain_axis_deg", fmt::format("{:.3f}", plain_worst.axis_deg));
  RecordProperty("robust_centre_mm", fmt::format("{:.3f}", robust_worst.centre_mm));
  RecordProperty("robust_axis_deg", fmt::format("{:.3f}", robust_worst.axis_deg));
  fmt::print("[robust figures] mode {}: plain worst centre {:.2f} mm, axis {:.2f} deg; robust worst centre "
             "{:.3f} mm, axis {:.3f} deg\n",
             GetParam() == osteon::MisregistrationMode::biased ? "biased" : "scatter", plain_worst.centre_mm,
             plain_worst.axis_deg, robust_worst.centre_mm, robust_worst.axis_deg);
  // Tolerances: 1 mm and 1 degree are the targets robust mode is specified to (README, "Robust
  // mode"), against the truth itself, not against another estimate. Nothing else eats into
  // them: on this mesh the plain estimators on the clean mesh agree with the truth to 1e-11
  // (frames_test.cpp: exact barycentres, exact sphere caps), so all of the error is the
  // misregistration's and the repair's; measured worst 0.25 mm and 0.16 degrees (README table),
  // a 4x / 6x margin for other seeds, compilers and FPUs. The plain figures below are the
  // converse: truly fooled by more than 10 mm and 3 degrees.
  EXPECT_LT(robust_worst.centre_mm, 1.0);
  EXPECT_LT(robust_worst.axis_deg, 1.0);
  if (GetParam() == osteon::MisregistrationMode::biased) {
    EXPECT_GT(plain_worst.centre_mm, 10.0);  // the plain estimators really are fooled
    EXPECT_GT(plain_worst.axis_deg, 3.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Misregistration, RobustMode,
                         ::testing::Values(osteon::MisregistrationMode::biased, osteon::MisregistrationMode::scatter),
                         [](const auto& pinfo) {
                           return pinfo.param == osteon::MisregistrationMode::biased ? std::string("Biased")
                                                                                    : std::string("Scatter");
                         });

TEST(Robust, CleanMeshIsLeftAlone) {
  const auto sk = osteon::generate_skeleton({.jitter = 0.01});
  const auto r = osteon::repair_misregistered(sk.anatomy.mesh);
  EXPECT_TRUE(r.has_connectivity);
  EXPECT_EQ(r.flagged_count, 0u);
  auto plain = osteon::compute_frames(sk.anatomy, osteon::builtin_recipe());
  auto robust = osteon::compute_frames(sk.anatomy, osteon::builtin_recipe(), {.robust = true});
  ASSERT_TRUE(plain && robust);
  for (std::size_t i = 0; i < plain->size(); ++i)
    osteon::test::expect_near_vec((*robust)[i].frame.centre, (*plain)[i].frame.centre, 1e-9, (*plain)[i].name);
  // And robust mode gives the truth: nothing is flagged, so the barycentres are exact and the
  // robust sphere fit of an exact cap is the sphere. Centres at 1e-9 m as above; axes at 1e-4
  // degrees, well above the 1e-6 degrees that acos resolves near 0.
  const Errors e = worst(*robust, analytic_frames(sk));
  EXPECT_LT(e.centre_mm, 1e-6);
  EXPECT_LT(e.axis_deg, 1e-4);
}

TEST(Robust, PointCloudWithoutConnectivityIsReportedAsSuch) {
  osteon::Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}};
  const auto r = osteon::repair_misregistered(m);
  EXPECT_FALSE(r.has_connectivity);
  EXPECT_EQ(r.flagged_count, 0u);
}

TEST(Robust, PerBoneRecipeSwitchOverridesTheDefault) {
  std::string text(osteon::builtin_recipe_text());
  const std::string key = "{\"name\": \"hips\", \"parent\": null,";
  const auto pos = text.find(key);
  ASSERT_NE(pos, std::string::npos);
  text.insert(pos + key.size(), " \"robust\": true,");
  auto recipe = osteon::parse_recipe(text, "robust-hips.json");
  ASSERT_TRUE(recipe) << recipe.error().message;
  const auto sk = osteon::generate_skeleton();
  auto f = osteon::compute_frames(sk.anatomy, *recipe);
  ASSERT_TRUE(f);
  EXPECT_TRUE(osteon::test::bone(*f, "hips").robust);
  EXPECT_FALSE(osteon::test::bone(*f, "chest").robust);
}

}  // namespace
