#include "test_util.hpp"

#include <sstream>

namespace {
using osteon::test::TempDir;

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Recipe, BuiltinHasTheSeedsThirteenBonesParentsFirst) {
  const auto& r = osteon::builtin_recipe();
  ASSERT_EQ(r.bones.size(), 13u);
  std::vector<std::string> names;
  for (const auto& b : r.bones) names.push_back(b.name);
  EXPECT_EQ(names, (std::vector<std::string>{"hips", "lower_spine", "chest", "shoulder_l", "shoulder_r",
                                             "upper_arm_l", "upper_arm_r", "forearm_l", "forearm_r", "thigh_l",
                                             "thigh_r", "shin_l", "shin_r"}));
  EXPECT_DOUBLE_EQ(r.min_cap_half_angle_deg, 30.0);
}

TEST(Recipe, RightSideSwapsFromAndToWhereTheSeedSaysOpposite) {
  const auto& r = osteon::builtin_recipe();
  auto find = [&](std::string_view n) -> const osteon::BoneRecipe& {
    for (const auto& b : r.bones)
      if (b.name == n) return b;
    throw std::out_of_range(std::string(n));
  };
  EXPECT_EQ(find("upper_arm_l").secondary_from(), std::vector<std::string>{"humerus_condyle_lateral_l"});
  EXPECT_EQ(find("upper_arm_r").secondary_from(), std::vector<std::string>{"humerus_condyle_medial_r"});
  EXPECT_EQ(find("thigh_r").secondary_to(), std::vector<std::string>{"femur_condyle_medial_r"});
  // Shoulders: the same rule on both sides.
  EXPECT_EQ(find("shoulder_r").secondary_from(), std::vector<std::string>{"scapula_inferior_r"});
  EXPECT_EQ(find("shoulder_r").cross, osteon::Axis::x);
  EXPECT_EQ(find("shoulder_r").secondary.axis, osteon::Axis::z);
}

TEST(Recipe, ExampleFileIsTheBuiltinRecipe) {
  const auto example = std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/recipes/seed.json";
  EXPECT_EQ(read(example), std::string(osteon::builtin_recipe_text()));
}

// The head and feet of examples/recipes/with-head.json written out by hand from the generator's
// analytic region centres (independent of the recipe machinery, like frames_test.cpp's seed
// bones): Y from the centre to the primary target, X the secondary direction made perpendicular
// to Y, Z = X x Y.
osteon::Frame analytic_yx(const glm::dvec3& c, const glm::dvec3& target, const glm::dvec3& xraw) {
  osteon::Frame f;
  f.centre = c;
  f.y = glm::normalize(target - c);
  f.x = glm::normalize(xraw - glm::dot(xraw, f.y) * f.y);
  f.z = glm::cross(f.x, f.y);
  return f;
}

void expect_frame_near(const osteon::Frame& a, const osteon::Frame& b, double tol, const std::string& what) {
  osteon::test::expect_near_vec(a.centre, b.centre, tol, what + " centre");
  osteon::test::expect_near_vec(a.x, b.x, tol, what + " x");
  osteon::test::expect_near_vec(a.y, b.y, tol, what + " y");
  osteon::test::expect_near_vec(a.z, b.z, tol, what + " z");
}

std::vector<osteon::BoneFrame> with_head_frames(const osteon::GeneratedSkeleton& sk) {
  const auto path = std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/recipes/with-head.json";
  auto r = osteon::load_recipe(path);
  EXPECT_TRUE(r) << r.error().message;
  if (!r) return {};
  auto frames = osteon::compute_frames(sk.anatomy, *r);
  EXPECT_TRUE(frames) << frames.error().message;
  return frames ? *frames : std::vector<osteon::BoneFrame>{};
}

TEST(Recipe, AddingABoneIsAnEditOfTheRecipe) {
  // examples/recipes/with-head.json adds a head and a foot per side to the seed's bones; the
  // built-in model carries the regions those bones need, so it runs on it unchanged.
  const auto sk = osteon::generate_skeleton();
  const auto frames = with_head_frames(sk);
  ASSERT_EQ(frames.size(), 16u);
  const auto& head = osteon::test::bone(frames, "head");
  EXPECT_EQ(head.parent.value_or(""), "chest");
  osteon::test::expect_near_vec(head.frame.centre, {0, 1.55, 0}, 1e-12);
  osteon::test::expect_near_vec(head.frame.y, {0, 1, 0}, 1e-12);
  osteon::test::expect_near_vec(head.frame.x, {1, 0, 0}, 1e-12);
  osteon::test::expect_near_vec(head.frame.z, {0, 0, 1}, 1e-12);
  for (const std::string s : {"l", "r"}) {
    const auto& foot = osteon::test::bone(frames, "foot_" + s);
    EXPECT_EQ(foot.parent.value_or(""), "shin_" + s);
    osteon::test::expect_near_vec(foot.frame.centre, {s == "l" ? -0.09 : 0.09, 0.06, 0.0}, 1e-12, foot.name);
    // Y forward and down from the talus to the metatarsal heads; X from medial to lateral on
    // the left (the patient's left, -X) and, reversed on the right, -X too, like the thigh.
    osteon::test::expect_near_vec(foot.frame.y, glm::normalize(glm::dvec3(0, -0.04, -0.15)), 1e-12, foot.name);
    osteon::test::expect_near_vec(foot.frame.x, {-1, 0, 0}, 1e-12, foot.name);
  }
}

TEST(Recipe, WithHeadMatchesAnalyticGroundTruthOnTheBuiltinModel) {
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    osteon::GeneratorOptions go;
    go.jitter = 0.015;  // every region moved up to 1.5 cm and turned: no axis is aligned with the world
    go.seed = seed;
    const auto sk = osteon::generate_skeleton(go);
    auto C = [&](const std::string& n) { return sk.region(n).centre; };
    const auto frames = with_head_frames(sk);
    ASSERT_EQ(frames.size(), 16u);
    const std::string tag = " seed " + std::to_string(seed);
    const auto& head = osteon::test::bone(frames, "head");
    expect_frame_near(head.frame, analytic_yx(C("skull_base"), C("skull_vertex"), C("ear_r") - C("ear_l")), 1e-11,
                      "head" + tag);
    EXPECT_LT(osteon::orthonormality_error(head.frame), 1e-12);
    for (const std::string s : {"l", "r"}) {
      const double sign = s == "l" ? 1.0 : -1.0;  // "on_right": "reverse"
      const auto& foot = osteon::test::bone(frames, "foot_" + s);
      expect_frame_near(foot.frame,
                        analytic_yx(C("talus_" + s), C("metatarsal_heads_" + s),
                                    sign * (C("foot_lateral_" + s) - C("foot_medial_" + s))),
                        1e-11, foot.name + tag);
      EXPECT_LT(osteon::orthonormality_error(foot.frame), 1e-12);
    }
  }
}

struct BadRecipe {
  const char* what;
  const char* json;
  const char* expect;  // substring of the message
};

class RecipeBadInput : public ::testing::TestWithParam<BadRecipe> {};

TEST_P(RecipeBadInput, IsRefusedWithAClearMessage) {
  const auto& p = GetParam();
  auto r = osteon::parse_recipe(p.json, "bad.json");
  ASSERT_FALSE(r) << p.what;
  EXPECT_NE(r.error().message.find("bad.json"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find(p.expect), std::string::npos) << r.error().message;
}

#define BONE(name, parent) \
  "{\"name\": \"" name "\", \"parent\": " parent ", \"centre\": {\"barycentre\": [\"a\"]}, " \
  "\"primary\": {\"axis\": \"y\", \"to\": {\"barycentre\": [\"b\"]}}, " \
  "\"secondary\": {\"axis\": \"x\", \"from\": [\"c\"], \"to\": [\"d\"]}, \"cross\": \"z\"}"

INSTANTIATE_TEST_SUITE_P(
    Recipe, RecipeBadInput,
    ::testing::Values(
        BadRecipe{"malformed", "{\"format\": \"osteon-recipe/1\", \"bones\": [", "malformed JSON"},
        BadRecipe{"format", "{\"format\": \"x\", \"bones\": []}", "format"},
        BadRecipe{"duplicate", "{\"format\": \"osteon-recipe/1\", \"bones\": [" BONE("a", "null") ", " BONE("a", "null") "]}",
                  "bone 'a': duplicate"},
        BadRecipe{"unknown parent", "{\"format\": \"osteon-recipe/1\", \"bones\": [" BONE("a", "\"zz\"") "]}",
                  "unknown bone 'zz'"},
        BadRecipe{"cyclic", "{\"format\": \"osteon-recipe/1\", \"bones\": [" BONE("a", "\"b\"") ", " BONE("b", "\"a\"") "]}",
                  "cyclic"},
        BadRecipe{"self parent", "{\"format\": \"osteon-recipe/1\", \"bones\": [" BONE("a", "\"a\"") "]}", "own parent"},
        BadRecipe{"axes", "{\"format\": \"osteon-recipe/1\", \"bones\": [{\"name\": \"a\", \"parent\": null, "
                          "\"centre\": {\"barycentre\": [\"a\"]}, \"primary\": {\"axis\": \"y\", \"to\": {\"bone\": \"a\"}}, "
                          "\"secondary\": {\"axis\": \"y\", \"from\": [\"c\"], \"to\": [\"d\"]}, \"cross\": \"z\"}]}",
                  "key 'cross'"},
        BadRecipe{"bad axis", "{\"format\": \"osteon-recipe/1\", \"bones\": [{\"name\": \"a\", \"parent\": null, "
                              "\"centre\": {\"barycentre\": [\"a\"]}, \"primary\": {\"axis\": \"w\", \"to\": {\"bone\": \"a\"}}}]}",
                  "key 'primary.axis'"},
        BadRecipe{"unknown target", "{\"format\": \"osteon-recipe/1\", \"bones\": [{\"name\": \"a\", \"parent\": null, "
                                    "\"centre\": {\"sphere_fit\": [\"a\"]}, \"primary\": {\"axis\": \"y\", \"to\": {\"bone\": \"q\"}}, "
                                    "\"secondary\": {\"axis\": \"x\", \"from\": [\"c\"], \"to\": [\"d\"]}, \"cross\": \"z\"}]}",
                  "unknown bone 'q'"},
        BadRecipe{"no centre", "{\"format\": \"osteon-recipe/1\", \"bones\": [{\"name\": \"a\", \"parent\": null}]}",
                  "key 'centre'"},
        BadRecipe{"sides", "{\"format\": \"osteon-recipe/1\", \"bones\": [{\"name\": \"arm\", \"sides\": [\"l\"], \"parent\": null}]}",
                  "{side}"},
        BadRecipe{"no bones", "{\"format\": \"osteon-recipe/1\", \"bones\": []}", "bones"},
        BadRecipe{"not object", "[1, 2]", "object"}));

TEST(Recipe, MissingFileIsAnIoError) {
  auto r = osteon::load_recipe("/nonexistent/recipe.json");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, osteon::ErrorKind::io);
  EXPECT_NE(r.error().message.find("/nonexistent/recipe.json"), std::string::npos);
}

TEST(Recipe, ChildrenWrittenBeforeParentsAreReorderedStably) {
  auto r = osteon::parse_recipe(
      "{\"format\": \"osteon-recipe/1\", \"bones\": [" BONE("c", "\"b\"") ", " BONE("b", "\"a\"") ", " BONE("a", "null") "]}",
      "order.json");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->bones[0].name, "a");
  EXPECT_EQ(r->bones[1].name, "b");
  EXPECT_EQ(r->bones[2].name, "c");
}

}  // namespace
