// Bone frames: analytic ground truth on the generated skeleton, the rest-orientation table,
// invariances (rigid motion + scale, vertex order, mirror symmetry) and every bad input.
#include "analytic_frames.hpp"
#include "test_util.hpp"

#include <algorithm>
#include <map>
#include <numeric>

namespace {
using osteon::test::analytic_frames;
using osteon::test::bone;
using osteon::test::expect_near_vec;

void expect_frame_near(const osteon::Frame& a, const osteon::Frame& b, double tol, const std::string& what) {
  expect_near_vec(a.centre, b.centre, tol, what + " centre");
  expect_near_vec(a.x, b.x, tol, what + " x");
  expect_near_vec(a.y, b.y, tol, what + " y");
  expect_near_vec(a.z, b.z, tol, what + " z");
}

std::vector<osteon::BoneFrame> frames_of(const osteon::Anatomy& a, bool robust = false) {
  osteon::FrameOptions o;
  o.robust = robust;
  auto f = osteon::compute_frames(a, osteon::builtin_recipe(), o);
  EXPECT_TRUE(f) << (f ? "" : f.error().message);
  return f ? *f : std::vector<osteon::BoneFrame>{};
}

TEST(Frames, MatchAnalyticGroundTruthOnTheGeneratedSkeleton) {
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    osteon::GeneratorOptions go;
    go.jitter = 0.015;  // every region moved up to 1.5 cm: no axis is aligned with the world
    go.seed = seed;
    const auto sk = osteon::generate_skeleton(go);
    const auto truth = analytic_frames(sk);
    const auto frames = frames_of(sk.anatomy);
    ASSERT_EQ(frames.size(), 13u);
    for (const auto& b : frames) {
      ASSERT_TRUE(truth.contains(b.name)) << b.name;
      expect_frame_near(b.frame, truth.at(b.name), 1e-11, b.name + " seed " + std::to_string(seed));
      EXPECT_LT(osteon::orthonormality_error(b.frame), 1e-12) << b.name;
    }
    EXPECT_NEAR(bone(frames, "thigh_l").fit->radius, 0.024, 1e-12);
    EXPECT_LT(bone(frames, "thigh_l").fit->rms, 1e-12);
    // Cap half-angle recomputed independently: mean direction of the labelled vertices from
    // the analytic centre, and the largest angle to any of them.
    const auto& head = sk.region("femur_head_l");
    glm::dvec3 mean(0.0);
    for (auto v : sk.anatomy.regions.at("femur_head_l")) mean += glm::normalize(sk.anatomy.mesh.vertices[v] - head.centre);
    double cap = 0.0;
    for (auto v : sk.anatomy.regions.at("femur_head_l"))
      cap = std::max(cap, osteon::test::angle_deg(mean, sk.anatomy.mesh.vertices[v] - head.centre));
    EXPECT_NEAR(bone(frames, "thigh_l").fit->cap_half_angle_deg, cap, 1e-9);
    EXPECT_GT(cap, 115.0);
  }
}

TEST(Frames, RestOrientationTableOfTheIssue) {
  const auto frames = frames_of(osteon::generate_skeleton().anatomy);
  const glm::dvec3 X(1, 0, 0), Y(0, 1, 0), Z(0, 0, 1);
  struct Row { const char* bone; glm::dvec3 x, y, z; };
  const Row table[] = {
      {"hips", X, Y, Z}, {"lower_spine", X, Y, Z}, {"chest", X, Y, Z},
      {"shoulder_l", -Z, -X, Y}, {"shoulder_r", Z, X, Y},
      {"upper_arm_l", X, -Y, -Z}, {"upper_arm_r", X, -Y, -Z},
      {"forearm_l", -X, -Y, Z}, {"forearm_r", -X, -Y, Z},
      {"thigh_l", -X, -Y, Z}, {"thigh_r", -X, -Y, Z},
      {"shin_l", -X, -Y, Z}, {"shin_r", -X, -Y, Z},
  };
  for (const auto& row : table) {
    const auto& b = bone(frames, row.bone);
    expect_near_vec(b.frame.x, row.x, 1e-12, std::string(row.bone) + " x");
    expect_near_vec(b.frame.y, row.y, 1e-12, std::string(row.bone) + " y");
    expect_near_vec(b.frame.z, row.z, 1e-12, std::string(row.bone) + " z");
  }
}

TEST(Frames, ParentsFollowTheSeed) {
  const auto frames = frames_of(osteon::generate_skeleton().anatomy);
  const std::map<std::string, std::string> parents = {
      {"lower_spine", "hips"}, {"chest", "lower_spine"}, {"shoulder_l", "chest"}, {"shoulder_r", "chest"},
      {"upper_arm_l", "shoulder_l"}, {"upper_arm_r", "shoulder_r"}, {"forearm_l", "upper_arm_l"},
      {"forearm_r", "upper_arm_r"}, {"thigh_l", "hips"}, {"thigh_r", "hips"}, {"shin_l", "thigh_l"},
      {"shin_r", "thigh_r"}};
  EXPECT_FALSE(bone(frames, "hips").parent.has_value());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& b = frames[i];
    if (b.name == "hips") continue;
    EXPECT_EQ(b.parent.value_or(""), parents.at(b.name));
    ASSERT_GE(b.parent_index, 0);
    EXPECT_LT(static_cast<std::size_t>(b.parent_index), i) << "parent before child";
    EXPECT_EQ(frames[static_cast<std::size_t>(b.parent_index)].name, parents.at(b.name));
  }
}

TEST(Frames, MoveWithAnyRigidMotionAndUniformScale) {
  osteon::GeneratorOptions go;
  go.jitter = 0.01;
  const auto sk = osteon::generate_skeleton(go);
  const auto before = frames_of(sk.anatomy);
  const glm::dmat3 R = glm::mat3_cast(glm::normalize(glm::dquat(0.3, -0.5, 0.7, 0.2)));
  const double s = 1000.0 / 1.7;  // metres -> something else entirely
  const glm::dvec3 t(12.5, -3.25, 800.0);
  osteon::Anatomy moved = sk.anatomy;
  for (auto& v : moved.mesh.vertices) v = s * (R * v) + t;
  const auto after = frames_of(moved);
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t i = 0; i < after.size(); ++i) {
    osteon::Frame expect;
    expect.centre = s * (R * before[i].frame.centre) + t;
    expect.x = R * before[i].frame.x;
    expect.y = R * before[i].frame.y;
    expect.z = R * before[i].frame.z;
    expect_near_vec(after[i].frame.centre, expect.centre, 1e-9 * s, after[i].name);
    expect_near_vec(after[i].frame.x, expect.x, 1e-9, after[i].name);
    expect_near_vec(after[i].frame.y, expect.y, 1e-9, after[i].name);
    expect_near_vec(after[i].frame.z, expect.z, 1e-9, after[i].name);
    if (before[i].fit) {
      EXPECT_NEAR(after[i].fit->radius, s * before[i].fit->radius, 1e-9 * s);
    }
  }
}

TEST(Frames, InvariantUnderShuffledVertexOrderWithLabelsFollowing) {
  osteon::GeneratorOptions go;
  go.jitter = 0.01;
  const auto sk = osteon::generate_skeleton(go);
  const auto before = frames_of(sk.anatomy);
  const std::size_t n = sk.anatomy.mesh.vertices.size();
  std::vector<std::uint32_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0u);
  std::mt19937 rng(7);
  std::shuffle(perm.begin(), perm.end(), rng);
  osteon::Anatomy shuffled = sk.anatomy;
  for (std::size_t i = 0; i < n; ++i) shuffled.mesh.vertices[perm[i]] = sk.anatomy.mesh.vertices[i];
  for (auto& t : shuffled.mesh.triangles)
    for (auto& v : t) v = perm[v];
  for (auto& [name, idx] : shuffled.regions)
    for (auto& v : idx) v = perm[v];
  ASSERT_TRUE(osteon::validate_regions(shuffled));
  const auto after = frames_of(shuffled);
  for (std::size_t i = 0; i < after.size(); ++i) expect_frame_near(after[i].frame, before[i].frame, 1e-12, after[i].name);
}

std::string swap_side(const std::string& n) {
  if (n.ends_with("_l")) return n.substr(0, n.size() - 2) + "_r";
  if (n.ends_with("_r")) return n.substr(0, n.size() - 2) + "_l";
  return n;
}

TEST(Frames, MirrorSymmetryThroughTheSagittalPlane) {
  osteon::GeneratorOptions go;
  go.jitter = 0.012;  // left and right differ, so the test cannot pass by symmetry alone
  const auto sk = osteon::generate_skeleton(go);
  const auto before = frames_of(sk.anatomy);
  osteon::Anatomy mirrored = sk.anatomy;
  for (auto& v : mirrored.mesh.vertices) v.x = -v.x;
  osteon::RegionMap swapped;
  for (auto& [name, idx] : mirrored.regions) swapped.emplace(swap_side(name), idx);
  mirrored.regions = std::move(swapped);
  const auto after = frames_of(mirrored);
  auto M = [](glm::dvec3 v) { return glm::dvec3(-v.x, v.y, v.z); };
  for (const auto& b : before) {
    const auto& m = bone(after, swap_side(b.name));
    expect_near_vec(m.frame.centre, M(b.frame.centre), 1e-12, b.name + " centre");
    expect_near_vec(m.frame.x, -M(b.frame.x), 1e-12, b.name + " x");
    expect_near_vec(m.frame.y, M(b.frame.y), 1e-12, b.name + " y");
    expect_near_vec(m.frame.z, M(b.frame.z), 1e-12, b.name + " z");
  }
}

TEST(Frames, AreOrthonormalAndRightHandedTo1e12) {
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    osteon::GeneratorOptions go;
    go.jitter = 0.03;
    go.seed = seed;
    go.scale = 0.5 + seed;
    for (const auto& b : frames_of(osteon::generate_skeleton(go).anatomy))
      EXPECT_LT(osteon::orthonormality_error(b.frame), 1e-12) << b.name;
  }
}

// ---- bad input -------------------------------------------------------------------------

osteon::Error frames_error(const osteon::Anatomy& a, const osteon::Recipe& r = osteon::builtin_recipe()) {
  auto f = osteon::compute_frames(a, r);
  EXPECT_FALSE(f);
  return f ? osteon::Error{} : f.error();
}

TEST(FramesBadInput, MissingRegionIsNamed) {
  auto a = osteon::generate_skeleton().anatomy;
  a.regions.erase("ilium_r");
  const auto e = frames_error(a);
  EXPECT_NE(e.message.find("region 'ilium_r'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("missing"), std::string::npos) << e.message;
}

TEST(FramesBadInput, EmptyRegionIsNamed) {
  auto a = osteon::generate_skeleton().anatomy;
  a.regions["ulna_head_l"].clear();
  const auto e = frames_error(a);
  EXPECT_NE(e.message.find("region 'ulna_head_l'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("empty"), std::string::npos) << e.message;
}

TEST(FramesBadInput, SphereFitOnFewerThanFourPoints) {
  auto a = osteon::generate_skeleton().anatomy;
  a.regions["femur_head_r"].resize(3);
  const auto e = frames_error(a);
  EXPECT_NE(e.message.find("region 'femur_head_r'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("at least 4"), std::string::npos) << e.message;
  EXPECT_EQ(e.kind, osteon::ErrorKind::geometry);
}

TEST(FramesBadInput, SphereFitOnCoplanarPoints) {
  auto a = osteon::generate_skeleton().anatomy;
  for (auto v : a.regions.at("humerus_head_l")) a.mesh.vertices[v].z = 0.0;  // flatten the head
  const auto e = frames_error(a);
  EXPECT_NE(e.message.find("region 'humerus_head_l'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("coplanar"), std::string::npos) << e.message;
}

TEST(FramesBadInput, SphereFitOnACapUnderTheThreshold) {
  const auto sk = osteon::generate_skeleton();
  auto a = sk.anatomy;
  const auto& head = sk.region("femur_head_l");
  const glm::dvec3 dir = glm::normalize(glm::dvec3(1.0, 1.0, 0.0));  // the generator's articular direction
  std::vector<std::uint32_t> cap;
  for (auto v : a.regions.at("femur_head_l"))
    if (osteon::test::angle_deg(a.mesh.vertices[v] - head.centre, dir) < 20.0) cap.push_back(v);
  ASSERT_GE(cap.size(), 4u);
  a.regions["femur_head_l"] = cap;
  const auto e = frames_error(a);
  EXPECT_NE(e.message.find("region 'femur_head_l'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("cap half-angle"), std::string::npos) << e.message;
}

TEST(FramesBadInput, SecondaryAxisParallelToPrimaryNamesTheBone) {
  const auto a = osteon::generate_skeleton().anatomy;
  std::string text(osteon::builtin_recipe_text());
  // hips: X from pelvis to l4_body, which is exactly along the primary (Y) axis.
  const std::string from = R"("from": ["ilium_l"], "to": ["ilium_r"]},
     "cross": "z"},
    {"name": "lower_spine")";
  const auto pos = text.find(from);
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, std::string(R"("from": ["ilium_l"], "to": ["ilium_r"]})").size(),
               R"("from": ["pelvis"], "to": ["l4_body"]})");
  auto r = osteon::parse_recipe(text, "parallel.json");
  ASSERT_TRUE(r) << r.error().message;
  const auto e = frames_error(a, *r);
  EXPECT_NE(e.message.find("bone 'hips'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("parallel"), std::string::npos) << e.message;
}

TEST(FramesBadInput, AntiParallelSecondaryIsRefusedToo) {
  auto a = osteon::generate_skeleton().anatomy;
  // Put ilium_r on the spine's axis below ilium_l: the secondary becomes anti-parallel to Y.
  const auto sk = osteon::generate_skeleton();
  for (auto v : a.regions.at("ilium_r")) a.mesh.vertices[v] = a.mesh.vertices[v] - sk.region("ilium_r").centre + sk.region("ilium_l").centre + glm::dvec3(0, -0.2, 0);
  const auto e = frames_error(a);
  EXPECT_NE(e.message.find("bone 'hips'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("(anti)parallel"), std::string::npos) << e.message;
}

}  // namespace

// Partial anatomies (FrameOptions::allow_partial): a knee only.
namespace {
using osteon::test::knee_only;
using osteon::test::knee_only_skipped;

osteon::FrameOptions partial(std::vector<std::string> required = {}) {
  osteon::FrameOptions o;
  o.allow_partial = true;
  o.required_bones = std::move(required);
  return o;
}

std::string skipped_text(const std::vector<osteon::SkippedBone>& s) {
  std::string t;
  for (const auto& b : s) {
    t += b.bone + ":";
    for (const auto& r : b.missing) t += " " + r;
    t += "\n";
  }
  return t;
}

TEST(FramesPartial, AKneeOnlyGivesTheShinAndNamesWhatEveryOtherBoneLacks) {
  const auto full = osteon::generate_skeleton().anatomy;
  const auto knee = knee_only(full);
  ASSERT_EQ(knee.regions.size(), 4u);  // femur_condyle_medial/lateral_l, tibia_intercondylar/malleolus_l
  auto f = osteon::compute_available_frames(knee, osteon::builtin_recipe(), partial());
  ASSERT_TRUE(f) << f.error().message;
  ASSERT_EQ(f->bones.size(), 1u);
  const auto& shin = f->bones[0];
  EXPECT_EQ(shin.name, "shin_l");
  EXPECT_EQ(shin.parent, std::optional<std::string>("thigh_l"));  // as the recipe says, though skipped
  EXPECT_EQ(shin.parent_index, -1);                               // no computed ancestor
  // The same frame as on the whole model (its X from the femoral condyles).
  const auto all = frames_of(full);  // (kept: `bone` returns a reference into it)
  const auto& whole = bone(all, "shin_l");
  expect_frame_near(shin.frame, whole.frame, 0.0, "shin_l");
  EXPECT_EQ(skipped_text(f->skipped), skipped_text(knee_only_skipped()));
  // The real-time core's input names no parent that is not there.
  const auto rest = osteon::to_bone_rest(f->bones);
  ASSERT_EQ(rest.size(), 1u);
  EXPECT_FALSE(rest[0].parent.has_value());
  // compute_frames with the option: the computed bones.
  auto v = osteon::compute_frames(knee, osteon::builtin_recipe(), partial());
  ASSERT_TRUE(v) << v.error().message;
  EXPECT_EQ(v->size(), 1u);
}

TEST(FramesPartial, WithoutTheOptionAMissingRegionIsStillAnError) {
  const auto e = frames_error(knee_only(osteon::generate_skeleton().anatomy));
  EXPECT_NE(e.message.find("region 'pelvis'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("missing from the manifest"), std::string::npos) << e.message;
}

TEST(FramesPartial, ACompleteAnatomyGivesTheSameFramesAndNothingSkipped) {
  const auto a = osteon::generate_skeleton().anatomy;
  auto f = osteon::compute_available_frames(a, osteon::builtin_recipe(), partial());
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_TRUE(f->skipped.empty());
  const auto strict = frames_of(a);
  EXPECT_EQ(osteon::frames_to_json(*f), osteon::frames_to_json(strict));
  ASSERT_EQ(f->bones.size(), strict.size());
  for (std::size_t i = 0; i < strict.size(); ++i) EXPECT_EQ(f->bones[i].parent_index, strict[i].parent_index);
}

TEST(FramesPartial, ASkippedParentsChildHangsFromTheNearestComputedAncestor) {
  auto a = osteon::generate_skeleton().anatomy;
  a.regions["femur_head_l"].clear();  // empty counts as absent
  auto f = osteon::compute_available_frames(a, osteon::builtin_recipe(), partial());
  ASSERT_TRUE(f) << f.error().message;
  ASSERT_EQ(f->skipped.size(), 1u);
  EXPECT_EQ(f->skipped[0].bone, "thigh_l");
  EXPECT_EQ(f->skipped[0].missing, (std::vector<std::string>{"femur_head_l"}));
  ASSERT_EQ(f->bones.size(), 12u);
  const auto& shin = bone(f->bones, "shin_l");
  EXPECT_EQ(shin.parent, std::optional<std::string>("thigh_l"));
  ASSERT_GE(shin.parent_index, 0);
  EXPECT_EQ(f->bones[static_cast<std::size_t>(shin.parent_index)].name, "hips");
  for (std::size_t i = 0; i < f->bones.size(); ++i) EXPECT_LT(f->bones[i].parent_index, static_cast<int>(i));
  for (const auto& r : osteon::to_bone_rest(f->bones)) {
    if (!r.parent) continue;
    EXPECT_TRUE(std::any_of(f->bones.begin(), f->bones.end(), [&](const auto& b) { return b.name == *r.parent; }))
        << r.name << " -> " << *r.parent;
    if (r.name == "shin_l") {
      EXPECT_EQ(*r.parent, "hips");
    }
  }
  // The JSON keeps the recipe's parent and lists the skipped bone.
  const auto json = osteon::frames_to_json(*f);
  EXPECT_NE(json.find(R"("name": "shin_l", "parent": "thigh_l")"), std::string::npos) << json;
  EXPECT_NE(json.find("\"skipped\": [\n  {\"bone\": \"thigh_l\", \"missing\": [\"femur_head_l\"]}\n]}\n"), std::string::npos)
      << json;
}

TEST(FramesPartial, RequiredBonesMustBeComputedAndKnown) {
  const auto knee = knee_only(osteon::generate_skeleton().anatomy);
  auto ok = osteon::compute_available_frames(knee, osteon::builtin_recipe(), partial({"shin_l"}));
  ASSERT_TRUE(ok) << ok.error().message;
  auto thigh = osteon::compute_available_frames(knee, osteon::builtin_recipe(), partial({"shin_l", "thigh_l"}));
  ASSERT_FALSE(thigh);
  EXPECT_NE(thigh.error().message.find("bone 'thigh_l'"), std::string::npos) << thigh.error().message;
  EXPECT_NE(thigh.error().message.find("region 'femur_head_l' (missing from the manifest)"), std::string::npos)
      << thigh.error().message;
  auto unknown = osteon::compute_available_frames(knee, osteon::builtin_recipe(), partial({"tail"}));
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("bone 'tail': not in the recipe"), std::string::npos) << unknown.error().message;
}

TEST(FramesPartial, NoComputableBoneIsAnErrorNamingTheMissingRegions) {
  auto a = osteon::generate_skeleton().anatomy;
  a.regions.clear();
  auto f = osteon::compute_available_frames(a, osteon::builtin_recipe(), partial());
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("no bone can be computed"), std::string::npos) << f.error().message;
  EXPECT_NE(f.error().message.find("region 'femur_head_l'"), std::string::npos) << f.error().message;
}

TEST(FramesPartial, AGeometricErrorInAComputableBoneIsStillAnError) {
  auto knee = knee_only(osteon::generate_skeleton().anatomy);
  knee.regions["femur_condyle_lateral_l"] = knee.regions["femur_condyle_medial_l"];  // shin_l's X: zero length
  auto f = osteon::compute_available_frames(knee, osteon::builtin_recipe(), partial());
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().kind, osteon::ErrorKind::geometry);
  EXPECT_NE(f.error().message.find("bone 'shin_l'"), std::string::npos) << f.error().message;
  EXPECT_NE(f.error().message.find("zero length"), std::string::npos) << f.error().message;
}
}  // namespace
