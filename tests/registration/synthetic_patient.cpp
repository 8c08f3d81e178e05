#include "synthetic_patient.hpp"

#include <osteon/anatomy/geometry.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <unordered_map>
#include <utility>

namespace osteon::testing {

// ---- random numbers ----

double Rng::uniform() {
  const std::uint64_t hi = g() >> 5;  // 27 bits
  const std::uint64_t lo = g() >> 6;  // 26 bits
  return static_cast<double>((hi << 26) | lo) * 0x1.0p-53;
}

double Rng::normal() {
  double u1 = uniform();
  while (u1 <= 0.0) u1 = uniform();
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

glm::dvec3 Rng::unit_vector() {
  const double z = 2.0 * uniform() - 1.0;
  const double phi = 2.0 * std::numbers::pi * uniform();
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

glm::dmat3 Rng::rotation() {
  const double u1 = uniform(), u2 = uniform(), u3 = uniform();
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const glm::dquat q(a * std::sin(2 * std::numbers::pi * u2), a * std::cos(2 * std::numbers::pi * u2),
                     b * std::sin(2 * std::numbers::pi * u3), b * std::cos(2 * std::numbers::pi * u3));
  return glm::mat3_cast(glm::normalize(q));
}

std::uint32_t part_seed(std::uint32_t seed, std::string_view part) {
  std::uint32_t h = 2166136261u;
  for (const char c : part) {
    h ^= static_cast<unsigned char>(c);
    h *= 16777619u;
  }
  return h ^ (seed * 0x9E3779B9u);
}

Similarity random_body_pose(std::uint32_t seed) {
  Rng rng(seed ^ 0xB0D1E5u);
  Similarity sim;
  sim.R = rng.rotation();
  sim.t = rng.unit_vector() * (0.5 * std::cbrt(rng.uniform()));
  sim.s = 0.85 + 0.30 * rng.uniform();
  return sim;
}

// ---- subdivision ----

void subdivide(Mesh& m, RegionMap& regions) {
  const auto n_old = static_cast<std::uint32_t>(m.vertices.size());
  std::unordered_map<std::uint64_t, std::uint32_t> mid;
  mid.reserve(m.triangles.size() * 2);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> ends;
  ends.reserve(m.triangles.size() * 3 / 2 + 8);
  auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
    const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
    const auto [it, inserted] = mid.try_emplace(key, static_cast<std::uint32_t>(n_old + ends.size()));
    if (inserted) ends.emplace_back(a, b);
    return it->second;
  };
  std::vector<std::array<std::uint32_t, 3>> tris;
  tris.reserve(m.triangles.size() * 4);
  for (const auto& t : m.triangles) {
    const std::uint32_t a = t[0], b = t[1], c = t[2];
    const std::uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    tris.push_back({a, ab, ca});
    tris.push_back({ab, b, bc});
    tris.push_back({ca, bc, c});
    tris.push_back({ab, bc, ca});
  }
  m.vertices.reserve(n_old + ends.size());
  for (const auto& [a, b] : ends) m.vertices.push_back(0.5 * (m.vertices[a] + m.vertices[b]));
  m.triangles = std::move(tris);
  std::vector<char> in(n_old, 0);
  for (auto& [name, idx] : regions) {
    for (const auto v : idx) in[v] = 1;
    for (std::size_t k = 0; k < ends.size(); ++k)
      if (in[ends[k].first] && in[ends[k].second]) idx.push_back(static_cast<std::uint32_t>(n_old + k));
    for (const auto v : idx)
      if (v < n_old) in[v] = 0;
  }
}

int subdivide_until(Mesh& m, RegionMap& regions, std::size_t min_vertices) {
  int levels = 0;
  while (m.vertices.size() < min_vertices && !m.triangles.empty()) {
    subdivide(m, regions);
    ++levels;
  }
  return levels;
}

// ---- parts of a template ----

std::vector<std::string> part_names(const Anatomy& tmpl) {
  std::vector<std::string> out;
  for (const auto& f : tmpl.mesh_files) out.push_back(std::filesystem::path(f).stem().string());
  return out;
}

std::optional<TemplatePart> extract_part(const Anatomy& tmpl, std::string_view part) {
  const auto names = part_names(tmpl);
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] != part) continue;
    const std::uint32_t first = i < tmpl.mesh_first_vertex.size() ? tmpl.mesh_first_vertex[i] : 0;
    const auto end = i + 1 < tmpl.mesh_first_vertex.size() ? tmpl.mesh_first_vertex[i + 1]
                                                           : static_cast<std::uint32_t>(tmpl.mesh.vertices.size());
    TemplatePart out;
    out.mesh.vertices.assign(tmpl.mesh.vertices.begin() + static_cast<std::ptrdiff_t>(first),
                             tmpl.mesh.vertices.begin() + static_cast<std::ptrdiff_t>(end));
    for (const auto& t : tmpl.mesh.triangles) {
      if (t[0] < first || t[0] >= end || t[1] < first || t[1] >= end || t[2] < first || t[2] >= end) continue;
      out.mesh.triangles.push_back({t[0] - first, t[1] - first, t[2] - first});
    }
    for (const auto& [name, idx] : tmpl.regions) {
      std::vector<std::uint32_t> local;
      for (const auto v : idx)
        if (v >= first && v < end) local.push_back(v - first);
      if (!local.empty()) out.regions.emplace(name, std::move(local));
    }
    return out;
  }
  return std::nullopt;
}

namespace {

std::string part_of_generated_region(const std::string& r) {
  if (r == "pelvis") return "sacrum";
  if (r == "ilium_l") return "pelvis_l";
  if (r == "ilium_r") return "pelvis_r";
  if (r == "l4_body") return "lumbar4";
  if (r == "lumbar_spine") return "lumbar2";
  if (r.starts_with("ribs")) return "ribcage";
  const std::string head = r.substr(0, r.find('_'));
  if (r.ends_with("_l") || r.ends_with("_r")) return head + r.substr(r.size() - 2);
  return head;
}

constexpr std::array<std::string_view, 21> kTemplateParts = {
    "pelvis_r", "pelvis_l", "sacrum",     "lumbar1",    "lumbar2",   "lumbar3",   "lumbar4",
    "lumbar5",  "ribcage",  "clavicle_l", "clavicle_r", "scapula_l", "scapula_r", "humerus_l",
    "humerus_r", "ulna_l",  "ulna_r",     "femur_l",    "femur_r",   "tibia_l",   "tibia_r"};

}  // namespace

Anatomy generated_template(const GeneratorOptions& options) {
  const GeneratedSkeleton gs = generate_skeleton(options);
  std::vector<std::string> order(kTemplateParts.begin(), kTemplateParts.end());
  for (const auto& r : gs.regions) {
    const auto p = part_of_generated_region(r.name);
    if (std::find(order.begin(), order.end(), p) == order.end()) order.push_back(p);
  }
  Anatomy out;
  out.source = "<generated template>";
  for (const auto& p : order) {
    const auto first = static_cast<std::uint32_t>(out.mesh.vertices.size());
    bool any = false;
    for (const auto& r : gs.regions) {
      if (part_of_generated_region(r.name) != p) continue;
      any = true;
      const auto base = static_cast<std::uint32_t>(out.mesh.vertices.size());
      const std::uint32_t lo = r.first_vertex, hi = r.first_vertex + r.mesh_vertex_count;
      for (std::uint32_t v = lo; v < hi; ++v) out.mesh.vertices.push_back(gs.anatomy.mesh.vertices[v]);
      for (const auto& t : gs.anatomy.mesh.triangles)
        if (t[0] >= lo && t[0] < hi) out.mesh.triangles.push_back({t[0] - lo + base, t[1] - lo + base, t[2] - lo + base});
      auto& dst = out.regions[r.name];
      for (const auto v : gs.anatomy.regions.find(r.name)->second) dst.push_back(v - lo + base);
    }
    if (!any) continue;
    out.mesh_files.push_back(p + ".obj");
    out.mesh_first_vertex.push_back(first);
  }
  return out;
}

Anatomy load_template_or_generated(const std::filesystem::path& source_dir, bool* is_real) {
  const auto path = source_dir / "data" / "template" / "template.json";
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    auto a = load_anatomy(path);
    if (!a) throw std::runtime_error("load_template_or_generated: " + a.error().message);
    if (is_real) *is_real = true;
    return std::move(*a);
  }
  if (is_real) *is_real = false;
  return generated_template();
}

// ---- warps ----

namespace {

struct Topology {
  std::vector<glm::dvec3> normal;    // area-weighted vertex normals (unit, or 0)
  std::vector<double> shortest_edge; // per vertex (inf without edges)
  std::vector<std::uint32_t> first;  // CSR: incident triangles of v are tri[first[v], first[v+1])
  std::vector<std::uint32_t> tri;
};

Topology topology(const Mesh& m) {
  const std::size_t n = m.vertices.size();
  Topology t;
  t.normal.assign(n, glm::dvec3(0.0));
  t.shortest_edge.assign(n, std::numeric_limits<double>::infinity());
  t.first.assign(n + 1, 0);
  for (const auto& f : m.triangles) {
    const glm::dvec3 &a = m.vertices[f[0]], &b = m.vertices[f[1]], &c = m.vertices[f[2]];
    const glm::dvec3 nrm = glm::cross(b - a, c - a);
    for (int k = 0; k < 3; ++k) {
      const auto v = f[static_cast<std::size_t>(k)], w = f[static_cast<std::size_t>((k + 1) % 3)];
      const double e = glm::length(m.vertices[w] - m.vertices[v]);
      t.shortest_edge[v] = std::min(t.shortest_edge[v], e);
      t.shortest_edge[w] = std::min(t.shortest_edge[w], e);
      t.normal[v] += nrm;
      ++t.first[v + 1];
    }
  }
  for (std::size_t v = 0; v < n; ++v) {
    t.first[v + 1] += t.first[v];
    const double l = glm::length(t.normal[v]);
    t.normal[v] = l > 0.0 ? t.normal[v] / l : glm::dvec3(0.0);
  }
  t.tri.resize(t.first[n]);
  std::vector<std::uint32_t> fill(t.first.begin(), t.first.end() - 1);
  for (std::size_t f = 0; f < m.triangles.size(); ++f)
    for (const auto v : m.triangles[f]) t.tri[fill[v]++] = static_cast<std::uint32_t>(f);
  return t;
}

// Each vertex moved in the plane normal to its vertex normal by at most jitter * its shortest
// incident edge (uniform in that disc), then projected onto the plane of the incident triangle
// whose centroid is nearest (a plane through the vertex, so the move only shrinks).
void jitter_vertices(Mesh& m, double jitter, Rng& rng) {
  if (jitter <= 0.0) return;
  const Topology topo = topology(m);
  const std::vector<glm::dvec3> p0 = m.vertices;
  for (std::size_t v = 0; v < p0.size(); ++v) {
    const double ang = 2.0 * std::numbers::pi * rng.uniform();
    const double rad = std::sqrt(rng.uniform());
    const glm::dvec3 n = topo.normal[v];
    if (n == glm::dvec3(0.0) || !std::isfinite(topo.shortest_edge[v])) continue;
    const glm::dvec3 helper = std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
    const glm::dvec3 e1 = glm::normalize(glm::cross(n, helper));
    const glm::dvec3 e2 = glm::cross(n, e1);
    const glm::dvec3 q = p0[v] + (jitter * topo.shortest_edge[v] * rad) * (std::cos(ang) * e1 + std::sin(ang) * e2);
    double best = std::numeric_limits<double>::infinity();
    glm::dvec3 out = p0[v];
    for (auto k = topo.first[v]; k < topo.first[v + 1]; ++k) {
      const auto& f = m.triangles[topo.tri[k]];
      const glm::dvec3 &a = p0[f[0]], &b = p0[f[1]], &c = p0[f[2]];
      const glm::dvec3 fn = glm::cross(b - a, c - a);
      const double fl = glm::length(fn);
      if (fl <= 0.0) continue;
      const double d = glm::length(q - (a + b + c) / 3.0);
      if (d < best) {
        best = d;
        const glm::dvec3 u = fn / fl;
        out = q - glm::dot(q - p0[v], u) * u;
      }
    }
    m.vertices[v] = out;
  }
}

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

glm::dvec3 rotate_about(glm::dvec3 p, glm::dvec3 origin, glm::dvec3 unit_axis, double angle) {
  const glm::dvec3 r = p - origin;
  const double c = std::cos(angle), s = std::sin(angle);
  return origin + r * c + glm::cross(unit_axis, r) * s + unit_axis * (glm::dot(unit_axis, r) * (1.0 - c));
}

void pose_and_noise(PatientPart& out, const Similarity& full, double sigma, Rng& rng) {
  for (auto& p : out.mesh.vertices) p = full.apply(p);
  if (sigma > 0.0)
    for (auto& p : out.mesh.vertices) p += sigma * glm::dvec3(rng.normal(), rng.normal(), rng.normal());
}

Similarity full_pose(const WarpOptions& o) {
  Similarity body = o.pose ? *o.pose : (o.random_pose ? random_body_pose(o.seed) : Similarity{});
  body.s *= o.units_per_metre;
  body.t *= o.units_per_metre;
  return body;
}

}  // namespace

std::vector<PatientPart> make_patient(const Anatomy& tmpl, const std::vector<std::string>& parts,
                                      const WarpOptions& o, Similarity* applied) {
  const Similarity full = full_pose(o);
  if (applied) *applied = full;
  std::vector<PatientPart> out;
  for (const auto& name : parts) {
    auto tp = extract_part(tmpl, name);
    if (!tp) throw std::invalid_argument("make_patient: no part '" + name + "' in " + tmpl.source);
    Rng rng(part_seed(o.seed, name));
    PatientPart pp;
    pp.part = name;
    PartWarp& w = pp.warp;
    // Measures of the template part (before subdivision).
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    for (const auto& v : tp->mesh.vertices) {
      lo = glm::min(lo, v);
      hi = glm::max(hi, v);
    }
    const glm::dvec3 ext = hi - lo;
    w.length = std::max({ext.x, ext.y, ext.z, 0.0});
    // Random draws, in a fixed order: stretch axis, field, jitter, noise.
    w.stretch_axis = rng.unit_vector();
    constexpr int kCentres = 6;
    std::array<glm::dvec3, kCentres> fc{}, fv{};
    for (int k = 0; k < kCentres; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      fc[kk] = lo + glm::dvec3(rng.uniform(), rng.uniform(), rng.uniform()) * ext;
      fv[kk] = rng.unit_vector() * (0.5 + 0.5 * rng.uniform());
    }

    Mesh mesh = std::move(tp->mesh);
    pp.truth = std::move(tp->regions);
    subdivide_until(mesh, pp.truth, o.min_vertices);
    jitter_vertices(mesh, o.jitter, rng);
    pp.source = mesh.vertices;
    // The femur's axis from the resampled surface (so the head's sphere turns onto itself).
    if (name.starts_with("femur") && name.size() > 2) {
      const std::string side = name.substr(name.size() - 2);
      const auto head = pp.truth.find("femur_head" + side);
      const auto med = pp.truth.find("femur_condyle_medial" + side);
      const auto lat = pp.truth.find("femur_condyle_lateral" + side);
      if ((side == "_l" || side == "_r") && head != pp.truth.end() && med != pp.truth.end() &&
          lat != pp.truth.end()) {
        const auto fit = fit_sphere(pp.source, head->second);
        if (fit) {
          w.anteversion = true;
          w.head_centre = fit->centre;
          w.knee_centre = 0.5 * (barycentre(pp.source, med->second) + barycentre(pp.source, lat->second));
          // Axis knee -> head (up). The neck turns forward (-Z) when the left femur turns by
          // + angle about it and the right by - angle.
          w.anteversion_rad = (side == "_l" ? 1.0 : -1.0) * o.femur_anteversion_deg * std::numbers::pi / 180.0;
        }
      }
    }
    auto& vs = mesh.vertices;
    // 1. anteversion
    if (w.anteversion && w.anteversion_rad != 0.0) {
      const glm::dvec3 axis = glm::normalize(w.head_centre - w.knee_centre);
      const double len = glm::length(w.head_centre - w.knee_centre);
      for (auto& p : vs) {
        const double t = glm::dot(w.head_centre - p, axis) / len;  // 0 at the head, 1 at the knee
        const double weight = 1.0 - smoothstep(0.15, 0.5, t);
        if (weight > 0.0) p = rotate_about(p, w.head_centre, axis, weight * w.anteversion_rad);
      }
    }
    // 2. stretch along one random axis through the centroid
    if (o.stretch != 0.0 && !vs.empty()) {
      glm::dvec3 c(0.0);
      for (const auto& p : vs) c += p;
      w.stretch_centre = c / static_cast<double>(vs.size());
      for (auto& p : vs) p += o.stretch * glm::dot(p - w.stretch_centre, w.stretch_axis) * w.stretch_axis;
    }
    // 3. smooth field: Gaussian RBFs (width half the length), max displacement smooth_fraction * length
    if (o.smooth_fraction > 0.0 && w.length > 0.0 && !vs.empty()) {
      const double inv2s2 = 1.0 / (2.0 * 0.25 * w.length * w.length);
      std::vector<glm::dvec3> d(vs.size(), glm::dvec3(0.0));
      double dmax = 0.0;
      for (std::size_t i = 0; i < vs.size(); ++i) {
        for (std::size_t k = 0; k < kCentres; ++k) {
          const glm::dvec3 r = vs[i] - fc[k];
          d[i] += fv[k] * std::exp(-glm::dot(r, r) * inv2s2);
        }
        dmax = std::max(dmax, glm::length(d[i]));
      }
      if (dmax > 0.0) {
        const double scale = o.smooth_fraction * w.length / dmax;
        for (std::size_t i = 0; i < vs.size(); ++i) vs[i] += scale * d[i];
      }
    }
    pp.mesh = std::move(mesh);
    // 4. pose, units, noise
    pose_and_noise(pp, full, o.noise_sigma, rng);
    out.push_back(std::move(pp));
  }
  return out;
}

Anatomy truth_anatomy(const std::vector<PatientPart>& parts) {
  Anatomy a;
  a.source = "<synthetic patient>";
  for (const auto& p : parts) {
    const auto base = static_cast<std::uint32_t>(a.mesh.vertices.size());
    a.mesh_files.push_back(p.part);
    a.mesh_first_vertex.push_back(base);
    a.mesh.vertices.insert(a.mesh.vertices.end(), p.mesh.vertices.begin(), p.mesh.vertices.end());
    for (const auto& t : p.mesh.triangles) a.mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    for (const auto& [name, idx] : p.truth) {
      auto& dst = a.regions[name];
      for (const auto v : idx) dst.push_back(v + base);
    }
  }
  for (auto& [name, idx] : a.regions) {
    std::sort(idx.begin(), idx.end());
    idx.erase(std::unique(idx.begin(), idx.end()), idx.end());
  }
  return a;
}

PatientPart resample(const Mesh& m, const RegionMap& regions, const WarpOptions& o, Similarity* applied) {
  const Similarity full = full_pose(o);
  if (applied) *applied = full;
  Rng rng(part_seed(o.seed, "<resample>"));
  PatientPart pp;
  pp.mesh = m;
  pp.truth = regions;
  subdivide_until(pp.mesh, pp.truth, o.min_vertices);
  jitter_vertices(pp.mesh, o.jitter, rng);
  pp.source = pp.mesh.vertices;
  pose_and_noise(pp, full, o.noise_sigma, rng);
  return pp;
}

// ---- defects ----

void keep_vertices(PatientPart& part, const std::vector<char>& keep) {
  constexpr auto kGone = std::numeric_limits<std::uint32_t>::max();
  const std::size_t n = part.mesh.vertices.size();
  std::vector<std::uint32_t> map(n, kGone);
  std::vector<glm::dvec3> vs, src;
  const bool has_source = part.source.size() == n;
  for (std::size_t v = 0; v < n; ++v) {
    if (!keep[v]) continue;
    map[v] = static_cast<std::uint32_t>(vs.size());
    vs.push_back(part.mesh.vertices[v]);
    if (has_source) src.push_back(part.source[v]);
  }
  std::vector<std::array<std::uint32_t, 3>> tris;
  for (const auto& t : part.mesh.triangles)
    if (map[t[0]] != kGone && map[t[1]] != kGone && map[t[2]] != kGone) tris.push_back({map[t[0]], map[t[1]], map[t[2]]});
  for (auto& [name, idx] : part.truth) {
    std::vector<std::uint32_t> out;
    for (const auto v : idx)
      if (v < n && map[v] != kGone) out.push_back(map[v]);
    idx = std::move(out);
  }
  part.mesh.vertices = std::move(vs);
  part.mesh.triangles = std::move(tris);
  if (has_source) part.source = std::move(src);
}

void cut_by_plane(PatientPart& part, glm::dvec3 point, glm::dvec3 normal) {
  std::vector<char> keep(part.mesh.vertices.size());
  for (std::size_t v = 0; v < keep.size(); ++v) keep[v] = glm::dot(part.mesh.vertices[v] - point, normal) >= 0.0;
  keep_vertices(part, keep);
}

void punch_holes(PatientPart& part, const std::vector<glm::dvec3>& centres, double radius) {
  std::vector<char> keep(part.mesh.vertices.size(), 1);
  const double r2 = radius * radius;
  for (std::size_t v = 0; v < keep.size(); ++v)
    for (const auto& c : centres) {
      const glm::dvec3 d = part.mesh.vertices[v] - c;
      if (glm::dot(d, d) <= r2) keep[v] = 0;
    }
  keep_vertices(part, keep);
}

Mesh triangle_soup(const Mesh& m) {
  Mesh out;
  out.vertices.reserve(m.triangles.size() * 3);
  out.triangles.reserve(m.triangles.size());
  for (const auto& t : m.triangles) {
    const auto b = static_cast<std::uint32_t>(out.vertices.size());
    for (const auto v : t) out.vertices.push_back(m.vertices[v]);
    out.triangles.push_back({b, b + 1, b + 2});
  }
  return out;
}

RegionMap soup_regions(const Mesh& m, const RegionMap& regions) {
  std::vector<std::vector<std::uint32_t>> corners(m.vertices.size());
  for (std::size_t f = 0; f < m.triangles.size(); ++f)
    for (std::size_t c = 0; c < 3; ++c) corners[m.triangles[f][c]].push_back(static_cast<std::uint32_t>(3 * f + c));
  RegionMap out;
  for (const auto& [name, idx] : regions) {
    std::vector<std::uint32_t> r;
    for (const auto v : idx)
      if (v < corners.size()) r.insert(r.end(), corners[v].begin(), corners[v].end());
    std::sort(r.begin(), r.end());
    out.emplace(name, std::move(r));
  }
  return out;
}

PatientPart triangle_soup(const PatientPart& part) {
  PatientPart out;
  out.part = part.part;
  out.warp = part.warp;
  out.mesh = triangle_soup(part.mesh);
  out.truth = soup_regions(part.mesh, part.truth);
  if (part.source.size() == part.mesh.vertices.size())
    for (const auto& t : part.mesh.triangles)
      for (const auto v : t) out.source.push_back(part.source[v]);
  return out;
}

Result<void> save_stl_binary(const Mesh& m, const std::filesystem::path& path) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return fail(ErrorKind::io, path.string() + ": cannot open for writing");
  std::array<char, 80> header{};
  constexpr std::string_view kHeader = "osteon synthetic patient, binary STL";
  std::memcpy(header.data(), kHeader.data(), kHeader.size());
  f.write(header.data(), header.size());
  auto put_u32 = [&](std::uint32_t x) {
    const std::array<char, 4> b{static_cast<char>(x & 0xFF), static_cast<char>((x >> 8) & 0xFF),
                                static_cast<char>((x >> 16) & 0xFF), static_cast<char>((x >> 24) & 0xFF)};
    f.write(b.data(), 4);
  };
  auto put_f32 = [&](double d) {
    const auto x = static_cast<float>(d);
    std::uint32_t u;
    std::memcpy(&u, &x, 4);
    put_u32(u);
  };
  put_u32(static_cast<std::uint32_t>(m.triangles.size()));
  for (const auto& t : m.triangles) {
    for (const auto v : t)
      if (v >= m.vertices.size()) return fail(ErrorKind::invalid, path.string() + ": triangle index out of range");
    const glm::dvec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
    glm::dvec3 n = glm::cross(b - a, c - a);
    const double l = glm::length(n);
    n = l > 0.0 ? n / l : glm::dvec3(0.0);
    for (int k = 0; k < 3; ++k) put_f32(n[k]);
    for (const auto* p : {&a, &b, &c})
      for (int k = 0; k < 3; ++k) put_f32((*p)[k]);
    const std::array<char, 2> attr{};
    f.write(attr.data(), 2);
  }
  f.close();
  if (!f) return fail(ErrorKind::io, path.string() + ": write failed");
  return {};
}

}  // namespace osteon::testing
