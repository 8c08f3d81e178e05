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

TEST(Recipe, AddingABoneIsAnEditOfTheRecipe) {
  // examples/recipes/with-head.json adds a head and a foot per side to the seed's bones;
  // the generated model is extended with the regions those bones need.
  const auto path = std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/recipes/with-head.json";
  auto r = osteon::load_recipe(path);
  ASSERT_TRUE(r) << r.error().message;
  auto sk = osteon::generate_skeleton();
  auto add_blob = [&](const std::string& name, glm::dvec3 c, double rad) {
    const auto first = static_cast<std::uint32_t>(sk.anatomy.mesh.vertices.size());
    for (int i = 0; i < 6; ++i) {
      glm::dvec3 d(0.0);
      d[i / 2] = (i % 2 ? -rad : rad);
      sk.anatomy.mesh.vertices.push_back(c + d);
    }
    auto& reg = sk.anatomy.regions[name];
    for (std::uint32_t v = first; v < first + 6; ++v) reg.push_back(v);
  };
  add_blob("skull_base", {0, 1.55, 0}, 0.02);
  add_blob("skull_vertex", {0, 1.72, 0}, 0.03);
  add_blob("ear_l", {-0.075, 1.62, 0}, 0.01);
  add_blob("ear_r", {0.075, 1.62, 0}, 0.01);
  for (const std::string s : {"l", "r"}) {
    const double x = s == "l" ? -0.09 : 0.09;
    add_blob("talus_" + s, {x, 0.06, 0.0}, 0.012);
    add_blob("metatarsal_heads_" + s, {x, 0.02, -0.15}, 0.015);
    add_blob("foot_medial_" + s, {x - (s == "l" ? -0.03 : 0.03), 0.03, -0.07}, 0.01);
    add_blob("foot_lateral_" + s, {x + (s == "l" ? -0.03 : 0.03), 0.03, -0.07}, 0.01);
  }
  auto frames = osteon::compute_frames(sk.anatomy, *r);
  ASSERT_TRUE(frames) << frames.error().message;
  EXPECT_EQ(frames->size(), 16u);
  const auto& head = osteon::test::bone(*frames, "head");
  EXPECT_EQ(head.parent.value_or(""), "chest");
  osteon::test::expect_near_vec(head.frame.centre, {0, 1.55, 0}, 1e-12);
  osteon::test::expect_near_vec(head.frame.y, {0, 1, 0}, 1e-12);
  osteon::test::expect_near_vec(head.frame.x, {1, 0, 0}, 1e-12);
  const auto& foot = osteon::test::bone(*frames, "foot_l");
  EXPECT_EQ(foot.parent.value_or(""), "shin_l");
  osteon::test::expect_near_vec(foot.frame.y, glm::normalize(glm::dvec3(0, -0.04, -0.15)), 1e-12);
  // Left foot: X from medial to lateral (to the patient's left, -X), like the thigh.
  EXPECT_LT(foot.frame.x.x, -0.99);
  EXPECT_GT(osteon::test::bone(*frames, "foot_r").frame.x.x, -1.01);
  EXPECT_LT(osteon::test::bone(*frames, "foot_r").frame.x.x, -0.99);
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
