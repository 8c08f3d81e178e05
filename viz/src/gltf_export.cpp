// The skinned skeleton as glTF 2.0 binary, built and written with tinygltf.
#include <osteon/viz/gltf_export.hpp>

#include <fmt/format.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <limits>

namespace osteon {

namespace {

// Appends typed data to the one buffer: a buffer view (4-byte aligned) and an accessor over it.
class Packer {
 public:
  explicit Packer(tinygltf::Model& m) : m_(m) { m_.buffers.resize(1); }

  template <class T>
  int add(const std::vector<T>& data, int component_type, int type, std::size_t count, int target = 0) {
    auto& bytes = m_.buffers[0].data;
    bytes.resize((bytes.size() + 3) / 4 * 4, 0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = bytes.size();
    view.byteLength = data.size() * sizeof(T);
    view.target = target;
    const auto* src = reinterpret_cast<const unsigned char*>(data.data());
    bytes.insert(bytes.end(), src, src + view.byteLength);
    m_.bufferViews.push_back(view);
    tinygltf::Accessor acc;
    acc.bufferView = static_cast<int>(m_.bufferViews.size() - 1);
    acc.componentType = component_type;
    acc.type = type;
    acc.count = count;
    m_.accessors.push_back(acc);
    return static_cast<int>(m_.accessors.size() - 1);
  }

  // Float data with min/max per component (as glTF requires for positions and animation times).
  int add_float(const std::vector<float>& data, int type, int components, int target = 0) {
    const std::size_t count = data.size() / static_cast<std::size_t>(components);
    const int a = add(data, TINYGLTF_COMPONENT_TYPE_FLOAT, type, count, target);
    auto& acc = m_.accessors[static_cast<std::size_t>(a)];
    acc.minValues.assign(static_cast<std::size_t>(components), std::numeric_limits<double>::infinity());
    acc.maxValues.assign(static_cast<std::size_t>(components), -std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < data.size(); ++i) {
      const auto c = i % static_cast<std::size_t>(components);
      acc.minValues[c] = std::min(acc.minValues[c], static_cast<double>(data[i]));
      acc.maxValues[c] = std::max(acc.maxValues[c], static_cast<double>(data[i]));
    }
    return a;
  }

 private:
  tinygltf::Model& m_;
};

void push(std::vector<float>& out, const glm::dvec3& v) {
  out.insert(out.end(), {static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z)});
}
void push(std::vector<float>& out, const glm::dquat& q) {  // glTF order: x, y, z, w
  out.insert(out.end(), {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z), static_cast<float>(q.w)});
}

// Area-weighted vertex normals (unit; +Y for vertices on no triangle).
std::vector<glm::dvec3> vertex_normals(const Mesh& mesh) {
  std::vector<glm::dvec3> n(mesh.vertices.size(), glm::dvec3(0.0));
  for (const auto& t : mesh.triangles) {
    const glm::dvec3 a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
    const glm::dvec3 w = glm::cross(b - a, c - a);
    for (const auto v : t) n[v] += w;
  }
  for (auto& v : n) {
    const double len = glm::length(v);
    v = len > 0.0 ? v / len : glm::dvec3(0.0, 1.0, 0.0);
  }
  return n;
}

struct Local {
  glm::dvec3 translation;
  glm::dquat rotation;
};

// The transform of (position, orientation) relative to the parent's (parent_pos, parent_rot).
Local relative(const glm::dvec3& pos, const glm::dquat& rot, const glm::dvec3* parent_pos, const glm::dquat* parent_rot) {
  if (parent_pos == nullptr) return {pos, rot};
  const glm::dquat inv = glm::conjugate(*parent_rot);
  return {inv * (pos - *parent_pos), glm::normalize(inv * rot)};
}

Result<void> add_animation(tinygltf::Model& model, Packer& pack, const std::vector<BoneFrame>& frames,
                           std::span<const PoseRecord> poses, const std::string& source) {
  const std::size_t nb = frames.size();
  // pose[k][b]: record k's pose of bone b.
  std::vector<std::vector<const RecordedBonePose*>> pose(poses.size(), std::vector<const RecordedBonePose*>(nb, nullptr));
  for (std::size_t k = 0; k < poses.size(); ++k) {
    for (const auto& p : poses[k].bones) {
      const auto it = std::find_if(frames.begin(), frames.end(), [&](const BoneFrame& f) { return f.name == p.name; });
      if (it == frames.end())
        return fail(ErrorKind::invalid, fmt::format("{}: seq {}: unknown bone '{}'", source, poses[k].seq, p.name));
      auto& slot = pose[k][static_cast<std::size_t>(it - frames.begin())];
      if (slot != nullptr)
        return fail(ErrorKind::invalid, fmt::format("{}: seq {}: bone '{}' given twice", source, poses[k].seq, p.name));
      slot = &p;
    }
    for (std::size_t b = 0; b < nb; ++b)
      if (pose[k][b] == nullptr)
        return fail(ErrorKind::invalid, fmt::format("{}: seq {}: bone '{}' missing", source, poses[k].seq, frames[b].name));
  }

  std::vector<float> times;
  for (const auto& r : poses) times.push_back(static_cast<float>(r.t - poses.front().t));
  for (std::size_t k = 1; k < times.size(); ++k)
    if (!(times[k] > times[k - 1]))
      return fail(ErrorKind::invalid, fmt::format("{}: seq {}: time not after the previous one in float seconds",
                                                  source, poses[k].seq));
  const int input = pack.add_float(times, TINYGLTF_TYPE_SCALAR, 1);

  tinygltf::Animation anim;
  anim.name = "recorded";
  for (std::size_t b = 0; b < nb; ++b) {
    std::vector<float> t, r;
    glm::dquat previous(1.0, 0.0, 0.0, 0.0);
    for (std::size_t k = 0; k < poses.size(); ++k) {
      const auto* p = pose[k][b];
      const int parent = frames[b].parent_index;
      const auto* pp = parent >= 0 ? pose[k][static_cast<std::size_t>(parent)] : nullptr;
      Local l = relative(p->position, p->orientation, pp ? &pp->position : nullptr, pp ? &pp->orientation : nullptr);
      if (k > 0 && glm::dot(l.rotation, previous) < 0.0) l.rotation = -l.rotation;  // shortest path
      previous = l.rotation;
      push(t, l.translation);
      push(r, l.rotation);
    }
    const auto add_channel = [&](const std::vector<float>& data, int type, int components, const char* path) {
      tinygltf::AnimationSampler s;
      s.input = input;
      s.output = pack.add_float(data, type, components);
      s.interpolation = "LINEAR";
      anim.samplers.push_back(s);
      tinygltf::AnimationChannel c;
      c.sampler = static_cast<int>(anim.samplers.size() - 1);
      c.target_node = static_cast<int>(b);
      c.target_path = path;
      anim.channels.push_back(c);
    };
    add_channel(t, TINYGLTF_TYPE_VEC3, 3, "translation");
    add_channel(r, TINYGLTF_TYPE_VEC4, 4, "rotation");
  }
  model.animations.push_back(std::move(anim));
  return {};
}

}  // namespace

Result<void> write_glb(const Anatomy& anatomy, const std::vector<BoneFrame>& frames,
                       std::span<const std::uint16_t> vertex_bone, std::span<const PoseRecord> poses,
                       const std::filesystem::path& out, const std::string& poses_source) {
  const Mesh& mesh = anatomy.mesh;
  const std::size_t nv = mesh.vertices.size();
  const std::size_t nb = frames.size();
  if (vertex_bone.size() != nv)
    return fail(ErrorKind::invalid, fmt::format("{}: {} vertex bones for {} vertices", anatomy.source, vertex_bone.size(), nv));
  if (nv == 0) return fail(ErrorKind::invalid, fmt::format("{}: no vertices to export", anatomy.source));

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "osteon export";
  Packer pack(model);

  // glTF is metres: the anatomy's positions (mesh, rest centres) are converted by its units.
  // (Recorded poses are metres already: the daemon publishes metres.)
  const double metres = anatomy.metres_per_unit();
  std::vector<Frame> rest(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    rest[b] = frames[b].frame;
    rest[b].centre *= metres;
  }

  // ---- the skeleton: node b = bone b, at its rest transform relative to its parent ----
  for (std::size_t b = 0; b < nb; ++b) {
    const BoneFrame& f = frames[b];
    tinygltf::Node node;
    node.name = f.name;
    const glm::dquat rot = rest[b].orientation();
    const Frame* parent = f.parent_index >= 0 ? &rest[static_cast<std::size_t>(f.parent_index)] : nullptr;
    const glm::dquat parent_rot = parent ? parent->orientation() : glm::dquat(1.0, 0.0, 0.0, 0.0);
    const Local l = relative(rest[b].centre, rot, parent ? &parent->centre : nullptr, parent ? &parent_rot : nullptr);
    node.translation = {l.translation.x, l.translation.y, l.translation.z};
    node.rotation = {l.rotation.x, l.rotation.y, l.rotation.z, l.rotation.w};
    model.nodes.push_back(std::move(node));
  }
  tinygltf::Scene scene;
  scene.name = "osteon";
  for (std::size_t b = 0; b < nb; ++b) {
    const int parent = frames[b].parent_index;
    if (parent >= 0)
      model.nodes[static_cast<std::size_t>(parent)].children.push_back(static_cast<int>(b));
    else
      scene.nodes.push_back(static_cast<int>(b));
  }

  // ---- the skin: inverse bind matrix = inverse of the bone's rest world transform ----
  std::vector<float> ibm;
  for (const Frame& f : rest) {
    const glm::dmat4 inv = glm::inverse(f.transform());
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) ibm.push_back(static_cast<float>(inv[c][r]));  // column-major
  }
  tinygltf::Skin skin;
  skin.name = "skeleton";
  skin.inverseBindMatrices = pack.add(ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, nb);
  for (std::size_t b = 0; b < nb; ++b) skin.joints.push_back(static_cast<int>(b));
  if (scene.nodes.size() == 1) skin.skeleton = scene.nodes.front();
  model.skins.push_back(skin);

  // ---- the mesh, every vertex bound rigidly to one bone ----
  std::vector<float> positions, normals, weights;
  std::vector<std::uint16_t> joints;
  positions.reserve(3 * nv);
  const auto vn = vertex_normals(mesh);
  for (std::size_t v = 0; v < nv; ++v) {
    if (vertex_bone[v] >= nb)
      return fail(ErrorKind::invalid, fmt::format("{}: vertex {}: bone index {} out of range", anatomy.source, v, vertex_bone[v]));
    push(positions, metres * mesh.vertices[v]);
    push(normals, vn[v]);
    joints.insert(joints.end(), {vertex_bone[v], 0, 0, 0});
    weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
  }
  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = pack.add_float(positions, TINYGLTF_TYPE_VEC3, 3, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.attributes["NORMAL"] = pack.add(normals, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, nv, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.attributes["JOINTS_0"] = pack.add(joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, nv, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.attributes["WEIGHTS_0"] = pack.add(weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, nv, TINYGLTF_TARGET_ARRAY_BUFFER);
  if (mesh.triangles.empty()) {
    prim.mode = TINYGLTF_MODE_POINTS;
  } else {
    std::vector<std::uint32_t> indices;
    indices.reserve(3 * mesh.triangles.size());
    for (const auto& t : mesh.triangles) indices.insert(indices.end(), t.begin(), t.end());
    prim.indices = pack.add(indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size(),
                            TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    prim.mode = TINYGLTF_MODE_TRIANGLES;
  }
  tinygltf::Mesh gmesh;
  gmesh.name = "bones";
  gmesh.primitives.push_back(prim);
  model.meshes.push_back(gmesh);
  tinygltf::Node mesh_node;
  mesh_node.name = "bones";
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  model.nodes.push_back(mesh_node);
  scene.nodes.push_back(static_cast<int>(nb));
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  if (!poses.empty()) {
    auto a = add_animation(model, pack, frames, poses, poses_source);
    if (!a) return a;
  }

  // To our own stream: tinygltf 2.7 reports success on a file it could not open.
  std::ofstream file(out, std::ios::binary | std::ios::trunc);
  if (!file) return fail(ErrorKind::io, fmt::format("{}: cannot open for writing", out.string()));
  tinygltf::TinyGLTF writer;
  const bool ok = writer.WriteGltfSceneToStream(&model, file, false, true);
  file.close();
  if (!ok || !file) return fail(ErrorKind::io, fmt::format("{}: cannot write glTF", out.string()));
  return {};
}

}  // namespace osteon
