// osteon export: the .glb read back with tinygltf: skeleton nodes, hierarchy, inverse bind
// matrices, vertex binding, and the animation reproducing the recorded world poses.
#include "../rt_core/test_model.hpp"

#include <osteon/viz/gltf_export.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>

namespace {
using osteon::test::TempDir;

struct Builtin {
  osteon::GeneratedSkeleton sk = osteon::generate_skeleton({.target_vertices = 4000});
  std::vector<osteon::BoneFrame> frames = *osteon::compute_frames(sk.anatomy, osteon::builtin_recipe());
  [[nodiscard]] std::size_t index(std::string_view name) const {
    for (std::size_t i = 0; i < frames.size(); ++i)
      if (frames[i].name == name) return i;
    throw std::out_of_range(std::string(name));
  }
};

tinygltf::Model load(const std::filesystem::path& p) {
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, p.string())) << err;
  EXPECT_TRUE(err.empty()) << err;
  EXPECT_TRUE(warn.empty()) << warn;
  return m;
}

// An accessor's elements as T (tightly packed views, as osteon writes them).
template <class T>
std::vector<T> read(const tinygltf::Model& m, int accessor) {
  const auto& a = m.accessors.at(static_cast<std::size_t>(accessor));
  const auto& v = m.bufferViews.at(static_cast<std::size_t>(a.bufferView));
  const auto& b = m.buffers.at(static_cast<std::size_t>(v.buffer));
  const auto n = a.count * static_cast<std::size_t>(tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type)));
  EXPECT_EQ(v.byteStride, 0u);
  std::vector<T> out(n);
  std::memcpy(out.data(), b.data.data() + v.byteOffset + a.byteOffset, n * sizeof(T));
  return out;
}

struct Pose {
  glm::dvec3 t{0.0};
  glm::dquat r{1.0, 0.0, 0.0, 0.0};
};
glm::dquat quat_xyzw(const float* q) { return {q[3], q[0], q[1], q[2]}; }

// World pose of every node from local TRS, parent before child (osteon's node order).
std::vector<Pose> compose(const std::vector<Pose>& local, const std::vector<osteon::BoneFrame>& frames) {
  std::vector<Pose> world(local.size());
  for (std::size_t b = 0; b < local.size(); ++b) {
    const int p = frames[b].parent_index;
    if (p < 0) {
      world[b] = local[b];
    } else {
      const Pose& wp = world[static_cast<std::size_t>(p)];
      world[b] = {wp.t + wp.r * local[b].t, wp.r * local[b].r};
    }
  }
  return world;
}

TEST(GltfExport, SkeletonNodesHierarchyAndInverseBindMatrices) {
  const Builtin m;
  TempDir dir;
  const auto out = dir.path() / "a.glb";
  const auto vb = osteon::assign_vertices(m.sk.anatomy, osteon::builtin_recipe(), m.frames);
  ASSERT_TRUE(vb) << vb.error().message;
  ASSERT_TRUE(osteon::write_glb(m.sk.anatomy, m.frames, *vb, {}, out));
  const auto g = load(out);
  const std::size_t nb = m.frames.size();
  ASSERT_EQ(nb, 13u);
  ASSERT_EQ(g.nodes.size(), nb + 1);  // the bones, then the mesh node
  ASSERT_EQ(g.skins.size(), 1u);
  EXPECT_TRUE(g.animations.empty());
  ASSERT_EQ(g.scenes.size(), 1u);
  const auto& skin = g.skins[0];
  ASSERT_EQ(skin.joints.size(), nb);

  std::vector<Pose> local(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const auto& node = g.nodes[b];
    EXPECT_EQ(node.name, m.frames[b].name);
    EXPECT_EQ(skin.joints[b], static_cast<int>(b));
    ASSERT_EQ(node.translation.size(), 3u);
    ASSERT_EQ(node.rotation.size(), 4u);
    local[b] = {{node.translation[0], node.translation[1], node.translation[2]},
                {node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]}};  // glTF: x, y, z, w
    // Hierarchy: a child of its parent's node, or a scene root.
    const int p = m.frames[b].parent_index;
    const auto& siblings = p < 0 ? g.scenes[0].nodes : g.nodes[static_cast<std::size_t>(p)].children;
    EXPECT_EQ(std::count(siblings.begin(), siblings.end(), static_cast<int>(b)), 1) << node.name;
  }
  EXPECT_EQ(g.nodes[13].name, "bones");
  EXPECT_EQ(g.nodes[13].skin, 0);

  const auto world = compose(local, m.frames);
  const auto ibm = read<float>(g, skin.inverseBindMatrices);
  ASSERT_EQ(ibm.size(), 16 * nb);
  for (std::size_t b = 0; b < nb; ++b) {
    // The nodes put each bone at its rest frame ...
    const auto& f = m.frames[b].frame;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(world[b].t[k], f.centre[k], 1e-12) << m.frames[b].name;
      EXPECT_NEAR((world[b].r * glm::dvec3(1, 0, 0))[k], f.x[k], 1e-12) << m.frames[b].name;
      EXPECT_NEAR((world[b].r * glm::dvec3(0, 1, 0))[k], f.y[k], 1e-12) << m.frames[b].name;
    }
    // ... and the inverse bind matrix (column-major) undoes that world transform.
    glm::dmat4 inv(1.0);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) inv[c][r] = static_cast<double>(ibm[16 * b + static_cast<std::size_t>(4 * c + r)]);
    glm::dmat4 w = glm::mat4_cast(world[b].r);
    w[3] = glm::dvec4(world[b].t, 1.0);
    const glm::dmat4 id = inv * w;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) EXPECT_NEAR(id[c][r], c == r ? 1.0 : 0.0, 1e-6) << m.frames[b].name;
  }
}

// glTF is metres: a manifest in millimetres (the metre model's vertices times 1000, "units":
// "mm") exports the same nodes, inverse bind matrices and vertex positions as the metre model.
TEST(GltfExport, MillimetreManifestExportsMetres) {
  const Builtin m;
  TempDir dir;
  osteon::GeneratedSkeleton mm = m.sk;
  for (auto& v : mm.anatomy.mesh.vertices) v *= 1000.0;
  mm.anatomy.units = osteon::LengthUnit::millimetre;
  const auto export_of = [&](const osteon::GeneratedSkeleton& sk, const std::string& name) {
    auto manifest = osteon::write_skeleton(sk, dir.path() / name);
    EXPECT_TRUE(manifest) << manifest.error().message;
    auto anatomy = osteon::load_anatomy(*manifest);
    EXPECT_TRUE(anatomy) << anatomy.error().message;
    auto frames = osteon::compute_frames(*anatomy, osteon::builtin_recipe());
    EXPECT_TRUE(frames) << frames.error().message;
    const auto vb = osteon::assign_vertices(*anatomy, osteon::builtin_recipe(), *frames);
    EXPECT_TRUE(vb) << vb.error().message;
    const auto out = dir.path() / (name + ".glb");
    EXPECT_TRUE(osteon::write_glb(*anatomy, *frames, *vb, {}, out));
    return load(out);
  };
  const auto gm = export_of(m.sk, "m");
  const auto gmm = export_of(mm, "mm");
  {
    std::ifstream in(dir.path() / "mm/anatomy.json");
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    EXPECT_NE(text.find("\"units\":\"mm\""), std::string::npos);  // written by save_manifest
  }
  ASSERT_EQ(gm.nodes.size(), gmm.nodes.size());
  for (std::size_t b = 0; b < m.frames.size(); ++b) {
    const auto& a = gm.nodes[b].translation;
    const auto& c = gmm.nodes[b].translation;
    ASSERT_EQ(a.size(), 3u);
    ASSERT_EQ(c.size(), 3u);
    const double len = std::hypot(a[0], a[1], a[2]);
    ASSERT_GT(len, 0.0) << gm.nodes[b].name;
    for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(c[k], a[k], 1e-9 * len) << gm.nodes[b].name << " translation " << k;
    // The same rotation: q and -q are one (aarch64's rounding of the mm frames picked the other sign).
    double dot = 0.0;
    for (std::size_t k = 0; k < 4; ++k) dot += gmm.nodes[b].rotation[k] * gm.nodes[b].rotation[k];
    EXPECT_NEAR(std::abs(dot), 1.0, 1e-9) << gm.nodes[b].name;
  }
  const auto ibm_m = read<float>(gm, gm.skins[0].inverseBindMatrices);
  const auto ibm_mm = read<float>(gmm, gmm.skins[0].inverseBindMatrices);
  ASSERT_EQ(ibm_m.size(), ibm_mm.size());
  for (std::size_t i = 0; i < ibm_m.size(); ++i) EXPECT_NEAR(ibm_mm[i], ibm_m[i], 1e-6) << i;
  const auto& pm = gm.meshes[0].primitives[0].attributes.at("POSITION");
  const auto& pmm = gmm.meshes[0].primitives[0].attributes.at("POSITION");
  const auto pos_m = read<float>(gm, pm);
  const auto pos_mm = read<float>(gmm, pmm);
  ASSERT_EQ(pos_m.size(), pos_mm.size());
  for (std::size_t i = 0; i < pos_m.size(); ++i) EXPECT_NEAR(pos_mm[i], pos_m[i], 1e-6) << i;
}

TEST(GltfExport, EveryVertexIsBoundRigidlyToItsBone) {
  const Builtin m;
  TempDir dir;
  const auto out = dir.path() / "a.glb";
  const auto vb = osteon::assign_vertices(m.sk.anatomy, osteon::builtin_recipe(), m.frames);
  ASSERT_TRUE(vb);
  ASSERT_TRUE(osteon::write_glb(m.sk.anatomy, m.frames, *vb, {}, out));
  const auto g = load(out);
  ASSERT_EQ(g.meshes.size(), 1u);
  const auto& prim = g.meshes[0].primitives.at(0);
  const std::size_t nv = m.sk.anatomy.mesh.vertices.size();
  EXPECT_EQ(g.accessors.at(static_cast<std::size_t>(prim.attributes.at("POSITION"))).count, nv);
  EXPECT_EQ(g.accessors.at(static_cast<std::size_t>(prim.indices)).componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
  EXPECT_EQ(read<std::uint32_t>(g, prim.indices).size(), 3 * m.sk.anatomy.mesh.triangles.size());
  const auto pos = read<float>(g, prim.attributes.at("POSITION"));
  const auto joints = read<std::uint16_t>(g, prim.attributes.at("JOINTS_0"));
  const auto weights = read<float>(g, prim.attributes.at("WEIGHTS_0"));
  ASSERT_EQ(joints.size(), 4 * nv);
  for (std::size_t v = 0; v < nv; ++v) {
    EXPECT_FLOAT_EQ(pos[3 * v + 1], static_cast<float>(m.sk.anatomy.mesh.vertices[v].y));
    ASSERT_EQ(weights[4 * v], 1.0f);
    ASSERT_EQ(weights[4 * v + 1] + weights[4 * v + 2] + weights[4 * v + 3], 0.0f);
  }
  // Regions: a bone's centre regions, its primary target, its secondary axis regions.
  for (const auto& [region, bone] : std::vector<std::pair<std::string, std::string>>{
           {"pelvis", "hips"}, {"ilium_r", "hips"}, {"l4_body", "lower_spine"}, {"ribs_l", "chest"},
           {"clavicle_acromial_r", "shoulder_r"}, {"scapula_inferior_l", "shoulder_l"},
           {"humerus_head_l", "upper_arm_l"}, {"humerus_condyle_medial_r", "upper_arm_r"},
           {"ulna_head_l", "forearm_l"}, {"femur_head_r", "thigh_r"}, {"femur_condyle_lateral_l", "thigh_l"},
           {"tibia_malleolus_r", "shin_r"}}) {
    const auto& idx = m.sk.anatomy.regions.at(region);
    ASSERT_FALSE(idx.empty());
    for (const auto v : idx) ASSERT_EQ(joints[4 * v], m.index(bone)) << region << " vertex " << v;
  }
  // An unlabelled vertex goes to the nearest bone centre: the back of a femoral head's sphere.
  const auto& head = m.sk.region("femur_head_l");
  const auto& cap = m.sk.anatomy.regions.at("femur_head_l");
  std::size_t unlabelled = 0;
  for (std::uint32_t v = head.first_vertex; v < head.first_vertex + head.mesh_vertex_count; ++v) {
    if (std::binary_search(cap.begin(), cap.end(), v)) continue;
    ++unlabelled;
    EXPECT_EQ(joints[4 * v], m.index("thigh_l")) << v;
  }
  EXPECT_GT(unlabelled, 0u);
}

TEST(GltfExport, ManifestSkinRangesComeFirst) {
  const Builtin m;
  TempDir dir;
  ASSERT_TRUE(osteon::write_skeleton(m.sk, dir.path() / "m"));
  const auto manifest = dir.path() / "m/anatomy.json";
  nlohmann::json j;
  std::ifstream(manifest) >> j;
  const auto pelvis0 = m.sk.anatomy.regions.at("pelvis").front();
  j["skin"] = {{"forearm_r", {{0, 9}, {pelvis0, pelvis0}}}, {"chest", {{20, 20}}}};
  std::ofstream(manifest) << j.dump();
  const auto anatomy = osteon::load_anatomy(manifest);  // messages name the manifest
  ASSERT_TRUE(anatomy) << anatomy.error().message;
  auto skin = osteon::load_skin_ranges(manifest);
  ASSERT_TRUE(skin) << skin.error().message;
  ASSERT_TRUE(skin->has_value());
  const auto vb = osteon::assign_vertices(*anatomy, osteon::builtin_recipe(), m.frames, &**skin);
  ASSERT_TRUE(vb) << vb.error().message;
  for (std::size_t v = 0; v < 10; ++v) EXPECT_EQ((*vb)[v], m.index("forearm_r"));
  EXPECT_EQ((*vb)[pelvis0], m.index("forearm_r"));
  EXPECT_EQ((*vb)[20], m.index("chest"));
  EXPECT_EQ((*vb)[m.sk.anatomy.regions.at("pelvis").back()], m.index("hips"));  // not in a range: its region

  const auto bad = [&](nlohmann::json s, std::string_view expect) {
    j["skin"] = std::move(s);
    std::ofstream(manifest) << j.dump();
    auto r = osteon::load_skin_ranges(manifest);
    std::string message;
    if (!r) {
      message = r.error().message;
    } else {
      auto a = osteon::assign_vertices(*anatomy, osteon::builtin_recipe(), m.frames, &**r);
      ASSERT_FALSE(a) << expect;
      message = a.error().message;
    }
    EXPECT_NE(message.find(expect), std::string::npos) << message;
    EXPECT_NE(message.find("anatomy.json"), std::string::npos) << message;
  };
  bad({{"tail", {{0, 1}}}}, "unknown bone 'tail'");
  bad({{"hips", {{5, 1}}}}, "bad range [5, 1]");
  bad({{"hips", {{0, 99999999}}}}, "beyond the mesh");
  bad({{"hips", {{0, 5}}}, {"chest", {{5, 6}}}}, "vertex 5 given to both");
  bad({{"hips", {1, 2}}}, "[first, last]");
  j.erase("skin");
  std::ofstream(manifest) << j.dump();
  auto none = osteon::load_skin_ranges(manifest);
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->has_value());
}

// Poses from the real-time core: the built-in mannequin's joints moved through a few cycles.
std::string recorded_poses(const osteon::SkeletonModel& model, std::size_t cycles) {
  osteon::PoseState st(model);
  std::string text;
  for (std::size_t k = 0; k < cycles; ++k) {
    for (std::size_t d = 0; d < model.dof_count; ++d)
      st.dof[d] = 0.35 * static_cast<double>(k) * std::sin(static_cast<double>(d) + 1.0);
    osteon::forward_kinematics(model, st);
    nlohmann::json rec = {{"seq", k}, {"t", 0.5 + 0.01 * static_cast<double>(k)}, {"bones", nlohmann::json::array()}};
    for (std::size_t b = 0; b < model.bone_count; ++b) {
      const auto& p = st.bones[b];
      rec["bones"].push_back({{"name", model.bone_names[b]},
                              {"position", {p.position.x, p.position.y, p.position.z}},
                              {"rotation", {p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z}},
                              {"flags", nlohmann::json::array()}});
    }
    text += rec.dump() + "\n";
  }
  return text;
}

TEST(GltfExport, AnimationReproducesTheRecordedWorldPoses) {
  const Builtin m;  // the same 4000-vertex model as builtin_model()
  const auto model = osteon::test::builtin_model();
  const std::string text = recorded_poses(*model, 5);
  const auto poses = osteon::parse_poses(text, "poses.jsonl");
  ASSERT_TRUE(poses) << poses.error().message;
  ASSERT_EQ(poses->size(), 5u);
  TempDir dir;
  const auto out = dir.path() / "anim.glb";
  const auto vb = osteon::assign_vertices(m.sk.anatomy, osteon::builtin_recipe(), m.frames);
  ASSERT_TRUE(vb);
  ASSERT_TRUE(osteon::write_glb(m.sk.anatomy, m.frames, *vb, *poses, out));
  const auto g = load(out);
  const std::size_t nb = m.frames.size();
  ASSERT_EQ(g.animations.size(), 1u);
  const auto& anim = g.animations[0];
  ASSERT_EQ(anim.channels.size(), 2 * nb);
  // local[k][node]: keyframe k's TRS of every node, from the channels.
  std::vector<std::vector<Pose>> local(5, std::vector<Pose>(nb));
  std::vector<int> seen(nb, 0);
  for (const auto& c : anim.channels) {
    const auto& s = anim.samplers.at(static_cast<std::size_t>(c.sampler));
    EXPECT_EQ(s.interpolation, "LINEAR");
    const auto times = read<float>(g, s.input);
    ASSERT_EQ(times.size(), 5u);
    EXPECT_FLOAT_EQ(times[0], 0.0f);
    EXPECT_NEAR(static_cast<double>(times[4]), 0.04, 1e-6);  // t - t0 as recorded
    const auto node = static_cast<std::size_t>(c.target_node);
    ASSERT_LT(node, nb);
    const auto out_data = read<float>(g, s.output);
    for (std::size_t k = 0; k < 5; ++k) {
      if (c.target_path == "translation") {
        local[k][node].t = glm::dvec3(out_data[3 * k], out_data[3 * k + 1], out_data[3 * k + 2]);
        seen[node] += 1;
      } else {
        ASSERT_EQ(c.target_path, "rotation");
        local[k][node].r = quat_xyzw(&out_data[4 * k]);
        seen[node] += 10;
      }
    }
  }
  for (std::size_t b = 0; b < nb; ++b) EXPECT_EQ(seen[b], 55) << m.frames[b].name;  // one of each, 5 keys
  for (const std::size_t k : {std::size_t{1}, std::size_t{4}}) {
    const auto world = compose(local[k], m.frames);
    for (const auto& p : (*poses)[k].bones) {
      const auto b = m.index(p.name);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(world[b].t[i], p.position[i], 1e-5) << p.name << " frame " << k;
      EXPECT_NEAR(std::abs(glm::dot(glm::normalize(world[b].r), p.orientation)), 1.0, 1e-6) << p.name << " frame " << k;
    }
  }
  // The poses really move: in frame 4 some bone is far from its rest orientation.
  double min_dot = 1.0;
  for (const auto& p : (*poses)[4].bones)
    min_dot = std::min(min_dot, std::abs(glm::dot(p.orientation, m.frames[m.index(p.name)].frame.orientation())));
  EXPECT_LT(min_dot, 0.99);
}

TEST(GltfExport, BadPosesAreRefusedWithTheLine) {
  const auto expect_error = [](const std::string& text, std::string_view what) {
    const auto r = osteon::parse_poses(text, "p.jsonl");
    ASSERT_FALSE(r) << what;
    EXPECT_NE(r.error().message.find(what), std::string::npos) << r.error().message;
  };
  const std::string ok = R"({"seq": 0, "t": 0.0, "bones": [{"name": "hips", "position": [0, 1, 0], "rotation": [1, 0, 0, 0]}]})";
  expect_error(ok + "\n{oops\n", "p.jsonl:2: malformed JSON");
  expect_error(ok + "\n\n" + ok + "\n", "p.jsonl:3: time 0 does not increase");
  expect_error(R"({"t": 0, "bones": [{"name": "hips", "position": [0, 1], "rotation": [1, 0, 0, 0]}]})", "p.jsonl:1: bone 'hips': 'position'");
  expect_error(R"({"t": 0, "bones": [{"name": "hips", "position": [0, 1, 0], "rotation": [0, 0, 0, 0]}]})", "zero rotation");
  expect_error(R"({"bones": []})", "key 't'");
  expect_error("\n", "no poses");

  // Every record must name every bone, and only known ones.
  const Builtin m;
  const auto vb = osteon::assign_vertices(m.sk.anatomy, osteon::builtin_recipe(), m.frames);
  ASSERT_TRUE(vb);
  TempDir dir;
  const auto partial = osteon::parse_poses(ok, "p.jsonl");
  ASSERT_TRUE(partial);
  auto r = osteon::write_glb(m.sk.anatomy, m.frames, *vb, *partial, dir.path() / "x.glb", "p.jsonl");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("p.jsonl: seq 0: bone 'lower_spine' missing"), std::string::npos) << r.error().message;
}

}  // namespace
