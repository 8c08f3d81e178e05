#include <osteon/anatomy/generator.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <span>
#include <stdexcept>
#include <string_view>

namespace osteon {
namespace {

struct Spec {
  const char* name;   // left-side name (suffix _l) or a midline name
  bool sided;
  glm::dvec3 centre;  // left side (x < 0 is the patient's left)
  glm::dvec3 radii;
  bool sphere;
  glm::dvec3 cap_dir;  // heads: articular direction (left side)
  double cap_deg;
};

// Metres, adult of about 1.7 m, anatomical pose. Chosen so that the seed's rules give the
// issue's rest-orientation table exactly (midline on x = 0, z = 0; limb chains vertical).
constexpr Spec kSpecs[] = {
    {"pelvis", false, {0.0, 1.00, 0.0}, {0.11, 0.07, 0.07}, false, {}, 0},
    {"ilium", true, {-0.13, 1.06, 0.0}, {0.03, 0.05, 0.025}, false, {}, 0},
    {"l4_body", false, {0.0, 1.13, 0.0}, {0.025, 0.015, 0.02}, false, {}, 0},
    {"lumbar_spine", false, {0.0, 1.22, 0.0}, {0.02, 0.06, 0.02}, false, {}, 0},
    {"ribs", false, {0.0, 1.36, 0.0}, {0.14, 0.12, 0.09}, false, {}, 0},
    {"ribs", true, {-0.14, 1.36, 0.0}, {0.02, 0.08, 0.05}, false, {}, 0},
    {"clavicle_sternal", true, {-0.03, 1.47, 0.0}, {0.012, 0.010, 0.010}, false, {}, 0},
    {"clavicle_acromial", true, {-0.17, 1.47, 0.0}, {0.012, 0.008, 0.010}, false, {}, 0},
    {"scapula_inferior", true, {-0.10, 1.30, 0.08}, {0.020, 0.015, 0.008}, false, {}, 0},
    {"scapula_superior", true, {-0.10, 1.44, 0.08}, {0.030, 0.015, 0.008}, false, {}, 0},
    {"humerus_head", true, {-0.19, 1.43, 0.0}, {0.024, 0.024, 0.024}, true, {0.8, 0.6, 0.0}, 110.0},
    {"humerus_condyle_medial", true, {-0.16, 1.12, 0.0}, {0.011, 0.011, 0.014}, false, {}, 0},
    {"humerus_condyle_lateral", true, {-0.22, 1.12, 0.0}, {0.011, 0.011, 0.014}, false, {}, 0},
    {"ulna_trochlea", true, {-0.19, 1.10, 0.0}, {0.010, 0.012, 0.012}, false, {}, 0},
    {"ulna_head", true, {-0.19, 0.86, 0.0}, {0.008, 0.008, 0.008}, false, {}, 0},
    {"femur_head", true, {-0.09, 0.93, 0.0}, {0.024, 0.024, 0.024}, true, {0.7071, 0.7071, 0.0}, 120.0},
    {"femur_condyle_medial", true, {-0.065, 0.50, 0.0}, {0.020, 0.020, 0.030}, false, {}, 0},
    {"femur_condyle_lateral", true, {-0.115, 0.50, 0.0}, {0.020, 0.020, 0.030}, false, {}, 0},
    {"tibia_intercondylar", true, {-0.09, 0.47, 0.0}, {0.010, 0.006, 0.010}, false, {}, 0},
    {"tibia_malleolus", true, {-0.09, 0.08, 0.0}, {0.012, 0.015, 0.012}, false, {}, 0},
    // The regions examples/recipes/with-head.json adds (a head, a foot per side): the head on the
    // midline (base below the vertex, the ears level on either side), each foot pointing forward
    // (-Z) from the talus under the malleolus, medial and lateral level across it. Appended after
    // the seed's regions, so that those keep their order in the mesh and in the jitter sequence
    // (their vertex counts shrink a little: the target is shared by surface area).
    {"skull_base", false, {0.0, 1.55, 0.0}, {0.020, 0.015, 0.020}, false, {}, 0},
    {"skull_vertex", false, {0.0, 1.72, 0.0}, {0.040, 0.015, 0.045}, false, {}, 0},
    {"ear", true, {-0.075, 1.62, 0.0}, {0.006, 0.015, 0.010}, false, {}, 0},
    {"talus", true, {-0.09, 0.06, 0.0}, {0.015, 0.012, 0.020}, false, {}, 0},
    {"metatarsal_heads", true, {-0.09, 0.02, -0.15}, {0.030, 0.010, 0.012}, false, {}, 0},
    {"foot_medial", true, {-0.06, 0.03, -0.07}, {0.008, 0.012, 0.030}, false, {}, 0},
    {"foot_lateral", true, {-0.12, 0.03, -0.07}, {0.008, 0.010, 0.030}, false, {}, 0},
};

// kSpecs[0, kSeedSpecs): the seed's regions; the rest: with-head.json's head and feet.
constexpr std::size_t kSeedSpecs = 20;
static_assert(std::string_view(kSpecs[kSeedSpecs].name) == "skull_base");

double ellipsoid_area(const glm::dvec3& r) {
  const double p = 1.6075;
  const double t = (std::pow(r.x * r.y, p) + std::pow(r.x * r.z, p) + std::pow(r.y * r.z, p)) / 3.0;
  return 4.0 * std::numbers::pi * std::pow(t, 1.0 / p);
}

// Deterministic on every platform (std distributions are not).
struct Rng {
  std::mt19937_64 g;
  explicit Rng(std::uint32_t seed) : g(seed) {}
  double uniform() { return static_cast<double>(g() >> 11) * 0x1.0p-53; }  // [0, 1)
  double symmetric() { return 2.0 * uniform() - 1.0; }                     // [-1, 1)
};

glm::dmat3 random_rotation(Rng& rng) {
  // Uniform random unit quaternion (Shoemake).
  const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const glm::dquat q(a * std::sin(2 * std::numbers::pi * u2), a * std::cos(2 * std::numbers::pi * u2),
                     b * std::sin(2 * std::numbers::pi * u3), b * std::cos(2 * std::numbers::pi * u3));
  return glm::mat3_cast(glm::normalize(q));
}

// Closed UV ellipsoid: `stacks` bands, 2*stacks slices; rings symmetric about the equator and
// evenly spaced slices make the vertex barycentre exactly the centre.
void add_ellipsoid(Mesh& mesh, const glm::dvec3& c, const glm::dvec3& r, const glm::dmat3& rot, int stacks) {
  const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
  const int slices = 2 * stacks;
  auto put = [&](const glm::dvec3& unit) { mesh.vertices.push_back(c + rot * (unit * r)); };
  put({0.0, 1.0, 0.0});
  for (int j = 1; j < stacks; ++j) {
    const double th = std::numbers::pi * j / stacks;
    for (int k = 0; k < slices; ++k) {
      const double ph = 2.0 * std::numbers::pi * k / slices;
      put({std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)});
    }
  }
  put({0.0, -1.0, 0.0});
  const auto s = static_cast<std::uint32_t>(slices);
  const auto ring = [&](int j, int k) {
    return base + 1 + static_cast<std::uint32_t>(j - 1) * s + static_cast<std::uint32_t>(k % slices);
  };
  const std::uint32_t bottom = base + 1 + static_cast<std::uint32_t>(stacks - 1) * s;
  for (int k = 0; k < slices; ++k) mesh.triangles.push_back({base, ring(1, k + 1), ring(1, k)});
  for (int j = 1; j + 1 < stacks; ++j) {
    for (int k = 0; k < slices; ++k) {
      mesh.triangles.push_back({ring(j, k), ring(j, k + 1), ring(j + 1, k)});
      mesh.triangles.push_back({ring(j, k + 1), ring(j + 1, k + 1), ring(j + 1, k)});
    }
  }
  for (int k = 0; k < slices; ++k) mesh.triangles.push_back({ring(stacks - 1, k), ring(stacks - 1, k + 1), bottom});
}

}  // namespace

const GeneratedRegion& GeneratedSkeleton::region(std::string_view name) const {
  for (const auto& r : regions)
    if (r.name == name) return r;
  throw std::out_of_range(fmt::format("no generated region '{}'", name));
}

GeneratedSkeleton generate_skeleton(const GeneratorOptions& options) {
  struct Item {
    std::string name;
    const Spec* spec;
    double mirror;  // -1 left (as written), +1 right
  };
  std::vector<Item> items;
  const std::span<const Spec> specs = std::span(kSpecs).first(options.head_and_feet ? std::size(kSpecs) : kSeedSpecs);
  for (const auto& s : specs) {
    if (s.sided) {
      items.push_back({std::string(s.name) + "_l", &s, 1.0});
      items.push_back({std::string(s.name) + "_r", &s, -1.0});
    } else {
      items.push_back({s.name, &s, 1.0});
    }
  }
  double total_area = 0.0;
  for (const auto& it : items) total_area += ellipsoid_area(it.spec->radii);

  GeneratedSkeleton out;
  out.anatomy.source = "<builtin>";
  Rng rng(options.seed);
  const double k = options.scale;
  for (const auto& it : items) {
    const Spec& s = *it.spec;
    const double share = static_cast<double>(options.target_vertices) * ellipsoid_area(s.radii) / total_area;
    // (stacks - 1) * 2 * stacks + 2 vertices
    const int stacks = std::max(3, static_cast<int>(std::lround((1.0 + std::sqrt(std::max(1.0, 1.0 + 2.0 * (share - 2.0)))) / 2.0)));
    glm::dvec3 c = s.centre;
    c.x *= it.mirror;
    glm::dmat3 rot(1.0);
    if (options.jitter > 0.0) {
      c += glm::dvec3(rng.symmetric(), rng.symmetric(), rng.symmetric()) * (options.jitter / k);
      if (!s.sphere) rot = random_rotation(rng);
    }
    GeneratedRegion g;
    g.name = it.name;
    g.centre = c * k;
    g.radii = s.radii * k;
    g.sphere = s.sphere;
    g.cap_half_angle_deg = s.cap_deg;
    g.first_vertex = static_cast<std::uint32_t>(out.anatomy.mesh.vertices.size());
    add_ellipsoid(out.anatomy.mesh, g.centre, g.radii, rot, stacks);
    g.mesh_vertex_count = static_cast<std::uint32_t>(out.anatomy.mesh.vertices.size()) - g.first_vertex;
    std::vector<std::uint32_t> labels;
    if (s.sphere) {
      glm::dvec3 dir = s.cap_dir;
      dir.x *= it.mirror;
      dir = glm::normalize(dir);
      const double min_cos = std::cos(s.cap_deg * std::numbers::pi / 180.0);
      for (std::uint32_t v = g.first_vertex; v < g.first_vertex + g.mesh_vertex_count; ++v) {
        const glm::dvec3 d = glm::normalize(out.anatomy.mesh.vertices[v] - g.centre);
        if (glm::dot(d, dir) >= min_cos - 1e-12) labels.push_back(v);
      }
    } else {
      for (std::uint32_t v = g.first_vertex; v < g.first_vertex + g.mesh_vertex_count; ++v) labels.push_back(v);
    }
    out.anatomy.regions.emplace(g.name, std::move(labels));
    out.regions.push_back(std::move(g));
  }
  return out;
}

std::size_t simulate_misregistration(Anatomy& anatomy, const MisregistrationOptions& options) {
  Rng rng(options.seed);
  std::vector<std::uint8_t> moved(anatomy.mesh.vertices.size(), 0);
  std::size_t count = 0;
  for (const auto& [name, idx] : anatomy.regions) {
    std::vector<std::uint32_t> pick(idx.begin(), idx.end());
    // Partial Fisher-Yates: the first k entries are a uniform random subset.
    const auto k = static_cast<std::size_t>(std::llround(options.fraction * static_cast<double>(pick.size())));
    for (std::size_t i = 0; i < k && i < pick.size(); ++i) {
      const auto j = i + static_cast<std::size_t>(rng.uniform() * static_cast<double>(pick.size() - i));
      std::swap(pick[i], pick[std::min(j, pick.size() - 1)]);
    }
    const glm::dvec3 sign(rng.uniform() < 0.5 ? -1.0 : 1.0, rng.uniform() < 0.5 ? -1.0 : 1.0,
                          rng.uniform() < 0.5 ? -1.0 : 1.0);
    for (std::size_t i = 0; i < k && i < pick.size(); ++i) {
      const auto v = pick[i];
      if (moved[v]) continue;
      moved[v] = 1;
      ++count;
      glm::dvec3 d;
      if (options.mode == MisregistrationMode::scatter) {
        d = glm::dvec3(rng.symmetric(), rng.symmetric(), rng.symmetric()) * options.max_offset;
      } else {
        d = sign * glm::dvec3(rng.uniform(), rng.uniform(), rng.uniform()) * options.max_offset;
      }
      anatomy.mesh.vertices[v] += d;
    }
  }
  return count;
}

Result<std::filesystem::path> write_skeleton(const GeneratedSkeleton& skeleton, const std::filesystem::path& dir,
                                             std::string_view ext) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return fail(ErrorKind::io, fmt::format("{}: cannot create folder: {}", dir.string(), ec.message()));
  const std::string mesh_name = "skeleton" + std::string(ext);
  Anatomy labelled = skeleton.anatomy;
  if (ext == ".stl") {
    // STL corners: facet f's corners are vertices 3f..3f+2. A region keeps every corner that
    // is one of its vertices.
    const Mesh& m = skeleton.anatomy.mesh;
    std::vector<std::vector<std::uint32_t>> corners_of(m.vertices.size());
    for (std::size_t f = 0; f < m.triangles.size(); ++f)
      for (std::size_t c = 0; c < 3; ++c) corners_of[m.triangles[f][c]].push_back(static_cast<std::uint32_t>(3 * f + c));
    for (auto& [name, idx] : labelled.regions) {
      std::vector<std::uint32_t> out;
      for (auto v : idx) out.insert(out.end(), corners_of[v].begin(), corners_of[v].end());
      idx = std::move(out);
    }
    labelled.mesh.vertices.resize(3 * m.triangles.size());
  }
  if (auto ok = save_mesh(skeleton.anatomy.mesh, dir / mesh_name); !ok) return std::unexpected(ok.error());
  auto manifest = dir / "anatomy.json";
  if (auto ok = save_manifest(labelled, {mesh_name}, manifest); !ok) return std::unexpected(ok.error());
  return manifest;
}

}  // namespace osteon
