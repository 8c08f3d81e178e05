#include "test_model.hpp"

namespace {

osteon::RigConfig rig_of(const std::string& toml) {
  auto r = osteon::parse_rig_config(toml, "rig.toml");
  EXPECT_TRUE(r) << (r ? "" : r.error().message);
  return r ? *r : osteon::RigConfig{};
}

TEST(SkeletonModel, BuiltinMannequinIsOrderedParentFirstWithRestTransforms) {
  const auto bones = osteon::test::builtin_bones(0.01);
  auto m = osteon::test::builtin_model(0.01);
  EXPECT_EQ(m->bone_count, 13u);
  EXPECT_EQ(m->channel_count, 30u);
  EXPECT_EQ(m->joint_count, 13u);
  for (std::size_t b = 0; b < m->bone_count; ++b) {
    EXPECT_LT(m->parent[b], static_cast<int>(b));
    // world = parent world * local, at rest.
    if (m->parent[b] >= 0) {
      const auto p = static_cast<std::size_t>(m->parent[b]);
      const glm::dquat w = m->rest_world_rotation[p] * m->rest_local_rotation[b];
      EXPECT_NEAR(std::abs(glm::dot(w, m->rest_world_rotation[b])), 1.0, 1e-14);
      const glm::dvec3 x = m->rest_world_position[p] + m->rest_world_rotation[p] * m->rest_local_position[b];
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(x[k], m->rest_world_position[b][k], 1e-14);
    }
  }
}

TEST(SkeletonModel, BeyondCapacityIsRefusedNotTruncated) {
  std::vector<osteon::BoneRest> chain;
  for (std::size_t i = 0; i <= osteon::kMaxBones; ++i) {
    osteon::BoneRest b;
    b.name = "b" + std::to_string(i);
    if (i > 0) b.parent = "b" + std::to_string(i - 1);
    b.frame.centre = {0, static_cast<double>(i), 0};
    chain.push_back(b);
  }
  auto m = osteon::build_skeleton_model(chain, {});
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("capacity of 64"), std::string::npos) << m.error().message;
  chain.pop_back();
  EXPECT_TRUE(osteon::build_skeleton_model(chain, {}));
  osteon::RigConfig rig;
  for (std::size_t c = 0; c <= osteon::kMaxChannels; ++c) rig.channels.push_back({"c" + std::to_string(c), {}});
  auto mc = osteon::build_skeleton_model(chain, rig);
  ASSERT_FALSE(mc);
  EXPECT_NE(mc.error().message.find("channels"), std::string::npos);
}

TEST(SkeletonModel, BadRigsNameTheBoneOrChannel) {
  const auto bones = osteon::test::builtin_bones();
  struct Case { const char* toml; const char* expect; };
  const Case cases[] = {
      {"[[joints]]\nbone = \"tail\"\ntype = \"hinge\"\naxes = [[1,0,0]]\n", "bone 'tail': no such bone"},
      {"[[joints]]\nbone = \"shin_l\"\ntype = \"hinge\"\naxes = [[1,0,0]]\ninputs = [{ channel = \"nope\" }]\n", "unknown channel 'nope'"},
      {"[[joints]]\nbone = \"shin_l\"\ntype = \"universal\"\naxes = [[1,0,0],[2,0,0]]\n", "parallel"},
      {"[[joints]]\nbone = \"shin_l\"\ntype = \"hinge\"\naxes = [[1,0,0]]\nneutral_deg = [10]\nlower_deg = [20]\nupper_deg = [30]\n", "neutral outside"},
      {"[[joints]]\nbone = \"shin_l\"\ntype = \"hinge\"\naxes = [[1,0,0]]\n[[joints]]\nbone = \"shin_l\"\ntype = \"hinge\"\naxes = [[1,0,0]]\n", "already has a joint"},
      {"[[channels]]\nname = \"a\"\n[[channels]]\nname = \"a\"\n", "channel 'a': duplicate"},
  };
  for (const auto& c : cases) {
    auto m = osteon::build_skeleton_model(bones, rig_of(c.toml));
    ASSERT_FALSE(m) << c.toml;
    EXPECT_NE(m.error().message.find(c.expect), std::string::npos) << m.error().message;
  }
}

TEST(RigConfig, ErrorsCarryFileLineAndKey) {
  struct Case { const char* toml; const char* expect; };
  const Case cases[] = {
      {"[[channels]]\nname = \"k\"\ncounts_per_rev = -4\n", "rig.toml:3: channel 'k': key 'counts_per_rev'"},
      {"[[channels]]\nname = \"k\"\nkind = \"magic\"\n", "key 'kind'"},
      {"[[channels]]\nname = \"k\"\ndirection = 2\n", "key 'direction'"},
      {"[[channels]]\nkind = \"absolute\"\n", "key 'name': missing"},
      {"[[joints]]\nbone = \"b\"\ntype = \"ball\"\nsequence = \"xxy\"\n", "key 'sequence'"},
      {"[[joints]]\nbone = \"b\"\ntype = \"hinge\"\n", "key 'axes'"},
      {"[[joints]]\nbone = \"b\"\ntype = \"hinge\"\naxes = [[1,0,0]]\nlower_deg = [1, 2]\n", "key 'lower_deg'"},
      {"[[joints]]\nbone = \"b\"\ntype = \"hinge\"\naxes = [[1,0,0]]\ninputs = [{ channel = \"c\", dof = 3 }]\n", "key 'inputs.dof'"},
      {"[[channels]]\nname = \"k\"\nfilter = { kind = \"kalman\" }\n", "key 'filter.kind'"},
      {"channels = 3\n", "key 'channels'"},
      {"[[channels]\nname = 1\n", "rig.toml:1"},
  };
  for (const auto& c : cases) {
    auto r = osteon::parse_rig_config(c.toml, "rig.toml");
    ASSERT_FALSE(r) << c.toml;
    EXPECT_NE(r.error().message.find(c.expect), std::string::npos) << r.error().message;
  }
}

TEST(RigConfig, ExampleFileIsTheBuiltinRig) {
  std::ifstream in(std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/builtin-rig.toml");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(text, std::string(osteon::builtin_rig_text()));
  auto r = osteon::parse_rig_config(text, "builtin-rig.toml");
  ASSERT_TRUE(r) << r.error().message;
  const auto& thoracic = r->joints[2];
  EXPECT_EQ(thoracic.bone, "chest");
  ASSERT_EQ(thoracic.inputs.size(), 4u);  // the differential
  EXPECT_EQ(thoracic.inputs[3].gain, -0.5);
}

}  // namespace
