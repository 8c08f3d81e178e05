// The synthetic patient generator: subdivision, label carrying, warps and their bounds, the
// body similarity's effect on the truth frames, scan defects and the binary STL writer.
#include "synthetic_patient.hpp"

#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/geometry.hpp>
#include <osteon/anatomy/mesh.hpp>
#include <osteon/anatomy/recipe.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <numbers>
#include <set>
#include <tuple>

#include <unistd.h>

namespace osteon::testing {
namespace {

using Edges = std::map<std::pair<std::uint32_t, std::uint32_t>, int>;
Edges edge_uses(const Mesh& m) {
  Edges e;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) {
      const auto a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
      ++e[{std::min(a, b), std::max(a, b)}];
    }
  return e;
}
std::map<int, std::size_t> histogram(const Edges& e) {
  std::map<int, std::size_t> h;
  for (const auto& [k, n] : e) ++h[n];
  return h;
}

bool g_real_template = false;
const Anatomy& tmpl() {
  // OSTEON_SYNTHETIC_GENERATED=1: the generated stand-in even when data/template exists.
  static const Anatomy a = std::getenv("OSTEON_SYNTHETIC_GENERATED") ? generated_template()
                                                                    : load_template_or_generated(OSTEON_SOURCE_DIR, &g_real_template);
  return a;
}

WarpOptions all_off() {
  WarpOptions o;
  o.smooth_fraction = 0.0;
  o.stretch = 0.0;
  o.femur_anteversion_deg = 0.0;
  o.noise_sigma = 0.0;
  o.jitter = 0.0;
  o.random_pose = false;
  o.min_vertices = 5000;
  return o;
}

// Patient in template metres (identity pose, unit scale) with only what `edit` turns on.
WarpOptions metres_only(void (*edit)(WarpOptions&)) {
  WarpOptions o = all_off();
  o.units_per_metre = 1.0;
  edit(o);
  return o;
}

TEST(SyntheticPatient, TemplateHasTheParts) {
  const auto names = part_names(tmpl());
  const bool file = std::filesystem::exists(std::filesystem::path(OSTEON_SOURCE_DIR) / "data/template/template.json");
  if (!std::getenv("OSTEON_SYNTHETIC_GENERATED")) {
    EXPECT_EQ(g_real_template, file);
  }
  ::testing::Test::RecordProperty("template", g_real_template ? "data/template/template.json" : "generated_template()");
  if (g_real_template) {
    EXPECT_EQ(names.size(), 21u);
  }
  for (const char* p : {"pelvis_r", "pelvis_l", "sacrum", "ribcage", "clavicle_l", "scapula_r", "humerus_l", "ulna_r",
                        "femur_l", "femur_r", "tibia_l", "tibia_r"})
    EXPECT_NE(std::find(names.begin(), names.end(), p), names.end()) << p;
}

TEST(SyntheticPatient, SubdivisionHonoursMinVerticesAndKeepsEdgeUses) {
  auto part = extract_part(tmpl(), "femur_l");
  ASSERT_TRUE(part);
  const Edges before = edge_uses(part->mesh);
  const auto h0 = histogram(before);
  ASSERT_EQ(h0.size(), 1u);
  ASSERT_EQ(h0.begin()->first, 2);  // closed
  Mesh m = part->mesh;
  RegionMap r = part->regions;
  const int levels = subdivide_until(m, r, 20000);
  EXPECT_GE(m.vertices.size(), 20000u);
  EXPECT_EQ(m.triangles.size(), part->mesh.triangles.size() << (2 * levels));
  for (const auto& t : m.triangles)
    for (const auto v : t) ASSERT_LT(v, m.vertices.size());
  const auto h1 = histogram(edge_uses(m));
  ASSERT_EQ(h1.size(), 1u);
  EXPECT_EQ(h1.begin()->first, 2);  // still closed
  // Euler characteristic of a closed mesh is kept: V - E + F.
  const auto chi = [](const Mesh& mm) {
    return static_cast<long>(mm.vertices.size()) - static_cast<long>(edge_uses(mm).size()) +
           static_cast<long>(mm.triangles.size());
  };
  EXPECT_EQ(chi(m), chi(part->mesh));

  // An open mesh: an edge used once is split into two used once, a shared one into two shared,
  // and each triangle adds 3 interior edges used twice.
  PatientPart open{"femur_l", part->mesh, part->regions, {}, {}};
  cut_by_plane(open, barycentre(part->mesh.vertices, part->regions.at("femur_head_l")), glm::dvec3(0.3, 1.0, 0.2));
  const auto o0 = histogram(edge_uses(open.mesh));
  ASSERT_GT(o0.count(1), 0u);
  Mesh om = open.mesh;
  RegionMap orr = open.truth;
  subdivide(om, orr);
  const auto o1 = histogram(edge_uses(om));
  EXPECT_EQ(o1.size(), 2u);
  EXPECT_EQ(o1.at(1), 2 * o0.at(1));
  EXPECT_EQ(o1.at(2), 2 * o0.at(2) + 3 * open.mesh.triangles.size());
}

TEST(SyntheticPatient, LabelsCarriedThroughSubdivision) {
  for (const char* name : {"femur_r", "ribcage", "humerus_l"}) {
    auto part = extract_part(tmpl(), name);
    ASSERT_TRUE(part);
    Mesh m = part->mesh;
    RegionMap r = part->regions;
    subdivide(m, r);
    ASSERT_EQ(r.size(), part->regions.size());
    for (const auto& [region, idx] : part->regions) {
      const std::set<std::uint32_t> in(idx.begin(), idx.end());
      std::set<std::pair<std::uint32_t, std::uint32_t>> both;
      for (const auto& t : part->mesh.triangles)
        for (int k = 0; k < 3; ++k) {
          const auto a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
          if (in.count(a) && in.count(b)) both.insert({std::min(a, b), std::max(a, b)});
        }
      std::set<std::tuple<double, double, double>> mids;
      for (const auto& [a, b] : both) {
        const glm::dvec3 q = 0.5 * (part->mesh.vertices[a] + part->mesh.vertices[b]);
        mids.insert({q.x, q.y, q.z});
      }
      const auto& got = r.at(region);
      EXPECT_EQ(got.size(), idx.size() + both.size()) << name << " " << region;
      EXPECT_TRUE(std::is_sorted(got.begin(), got.end()));
      // and each new member is the midpoint of such an edge: its position is one
      for (const auto v : got) {
        if (v < part->mesh.vertices.size()) {
          EXPECT_TRUE(in.count(v));
          continue;
        }
        ASSERT_TRUE(mids.count({m.vertices[v].x, m.vertices[v].y, m.vertices[v].z})) << region << " vertex " << v;
      }
    }
  }
}

// With every warp off and a known pose, the truth anatomy's frames are the subdivided template's
// frames mapped through the similarity.
TEST(SyntheticPatient, FramesFollowTheSimilarityWithWarpsOff) {
  WarpOptions o = all_off();
  Similarity body;
  Rng rng(7);
  body.R = rng.rotation();
  body.t = {0.21, -0.33, 0.12};
  body.s = 1.09;
  o.pose = body;
  const auto names = part_names(tmpl());
  Similarity full;
  const auto patient = make_patient(tmpl(), names, o, &full);
  EXPECT_DOUBLE_EQ(full.s, 1.09 * 1000.0);
  // The reference: the same subdivision, no pose.
  WarpOptions ref_o = all_off();
  ref_o.units_per_metre = 1.0;
  const auto ref = make_patient(tmpl(), names, ref_o);
  const auto a = compute_frames(truth_anatomy(patient), builtin_recipe());
  const auto b = compute_frames(truth_anatomy(ref), builtin_recipe());
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(b) << b.error().message;
  ASSERT_EQ(a->size(), 13u);
  ASSERT_EQ(a->size(), b->size());
  for (std::size_t i = 0; i < a->size(); ++i) {
    const Frame& fa = (*a)[i].frame;
    const Frame& fb = (*b)[i].frame;
    // mapped by hand (not through `full`): metres -> s R p + t -> mm
    const glm::dvec3 c = 1000.0 * (body.s * (body.R * fb.centre) + body.t);
    EXPECT_LE(glm::length(fa.centre - c), 1e-9 * glm::length(c)) << (*a)[i].name;
    EXPECT_LE(glm::length(fa.x - body.R * fb.x), 1e-9) << (*a)[i].name;
    EXPECT_LE(glm::length(fa.y - body.R * fb.y), 1e-9) << (*a)[i].name;
    EXPECT_LE(glm::length(fa.z - body.R * fb.z), 1e-9) << (*a)[i].name;
    EXPECT_LE(glm::length(full.apply(fb.centre) - c), 1e-9 * glm::length(c));
  }
  // Not compared with the template's own frames: subdivision moves vertex barycentres (the
  // midpoints are not spread like the vertices), and a centre pooled over regions of two parts
  // (chest: lumbar_spine + ribs) follows the parts' relative vertex densities (16 cm here).
}

TEST(SyntheticPatient, GeneratedStandInHasTheGeneratorsFrames) {
  const Anatomy g = generated_template();
  EXPECT_EQ(part_names(g).size(), 18u);
  const auto a = compute_frames(g, builtin_recipe());
  const auto b = compute_frames(generate_skeleton({.head_and_feet = false}).anatomy, builtin_recipe());
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a->size(), b->size());
  for (std::size_t i = 0; i < a->size(); ++i)
    EXPECT_LT(glm::length((*a)[i].frame.centre - (*b)[i].frame.centre), 1e-12) << (*a)[i].name;
}

double max_displacement(const PatientPart& p) {
  double m = 0.0;
  for (std::size_t i = 0; i < p.mesh.vertices.size(); ++i) m = std::max(m, glm::length(p.mesh.vertices[i] - p.source[i]));
  return m;
}

TEST(SyntheticPatient, SmoothFieldReachesItsBoundExactly) {
  const auto o = metres_only([](WarpOptions& w) { w.smooth_fraction = 0.03; });
  for (const auto& p : make_patient(tmpl(), {"femur_l", "ribcage", "clavicle_r", "sacrum"}, o)) {
    ASSERT_EQ(p.source.size(), p.mesh.vertices.size());
    EXPECT_NEAR(max_displacement(p), 0.03 * p.warp.length, 1e-12) << p.part;
    EXPECT_GT(p.warp.length, 0.0);
  }
}

TEST(SyntheticPatient, StretchIsAlongOneAxisAndScalesItsExtent) {
  const auto o = metres_only([](WarpOptions& w) { w.stretch = 0.10; });
  for (const auto& p : make_patient(tmpl(), {"femur_r", "scapula_l", "ribcage"}, o)) {
    const glm::dvec3 a = p.warp.stretch_axis;
    EXPECT_NEAR(glm::length(a), 1.0, 1e-12);
    double lo0 = 1e9, hi0 = -1e9, lo1 = 1e9, hi1 = -1e9;
    for (std::size_t i = 0; i < p.source.size(); ++i) {
      const glm::dvec3 d = p.mesh.vertices[i] - p.source[i];
      EXPECT_LE(glm::length(d), 0.10 * glm::length(p.source[i] - p.warp.stretch_centre) + 1e-12);
      EXPECT_LE(glm::length(d - glm::dot(d, a) * a), 1e-12);  // along the axis only
      lo0 = std::min(lo0, glm::dot(p.source[i], a));
      hi0 = std::max(hi0, glm::dot(p.source[i], a));
      lo1 = std::min(lo1, glm::dot(p.mesh.vertices[i], a));
      hi1 = std::max(hi1, glm::dot(p.mesh.vertices[i], a));
    }
    EXPECT_NEAR((hi1 - lo1) / (hi0 - lo0), 1.10, 1e-9) << p.part;
  }
}

TEST(SyntheticPatient, AnteversionTwistsTheHeadAndLeavesTheCondyles) {
  const auto o = metres_only([](WarpOptions& w) { w.femur_anteversion_deg = 15.0; });
  const auto noop = make_patient(tmpl(), {"tibia_l"}, o);
  EXPECT_EQ(max_displacement(noop[0]), 0.0);  // not a femur
  for (const auto& p : make_patient(tmpl(), {"femur_l", "femur_r"}, o)) {
    const std::string side = p.part.substr(p.part.size() - 2);
    ASSERT_TRUE(p.warp.anteversion) << p.part;
    const glm::dvec3 h = p.warp.head_centre;
    const glm::dvec3 axis = glm::normalize(h - p.warp.knee_centre);
    const double theta = 15.0 * std::numbers::pi / 180.0;
    for (std::size_t i = 0; i < p.source.size(); ++i) {
      const glm::dvec3 r = p.source[i] - h;
      const double dist = glm::length(r - glm::dot(r, axis) * axis);
      EXPECT_LE(glm::length(p.mesh.vertices[i] - p.source[i]), 2.0 * dist * std::sin(theta / 2.0) + 1e-12);
    }
    for (const char* c : {"femur_condyle_medial", "femur_condyle_lateral"})
      for (const auto v : p.truth.at(std::string(c) + side)) EXPECT_EQ(p.mesh.vertices[v], p.source[v]) << c;
    // The head: its sphere stays, its articular cap (the labelled vertices) turns by 15 degrees
    // about the axis, forward (-Z).
    const auto& cap = p.truth.at("femur_head" + side);
    const auto fit0 = fit_sphere(p.source, cap);
    const auto fit1 = fit_sphere(p.mesh.vertices, cap);
    ASSERT_TRUE(fit0 && fit1);
    EXPECT_LT(glm::length(fit1->centre - fit0->centre), 1e-9);
    auto across = [&](glm::dvec3 q) {
      const glm::dvec3 r = q - h;
      return r - glm::dot(r, axis) * axis;
    };
    const glm::dvec3 b0 = across(barycentre(p.source, cap)), b1 = across(barycentre(p.mesh.vertices, cap));
    ASSERT_GT(glm::length(b0), 1e-3);
    const double angle = std::atan2(glm::dot(glm::cross(b0, b1), axis), glm::dot(b0, b1));
    EXPECT_NEAR(std::abs(angle), theta, 1e-9) << p.part;
    EXPECT_LT(barycentre(p.mesh.vertices, cap).z, barycentre(p.source, cap).z) << p.part << ": not forward";
  }
}

TEST(SyntheticPatient, JitterStaysOnTheSurfaceWithinItsBound) {
  const auto o = metres_only([](WarpOptions& w) { w.jitter = 0.3; });
  const auto p = make_patient(tmpl(), {"humerus_r"}, o)[0];
  auto ref = extract_part(tmpl(), "humerus_r");
  ASSERT_TRUE(ref);
  subdivide_until(ref->mesh, ref->regions, o.min_vertices);
  const Mesh& m = ref->mesh;
  ASSERT_EQ(m.vertices.size(), p.mesh.vertices.size());
  EXPECT_EQ(m.triangles, p.mesh.triangles);
  std::vector<double> shortest(m.vertices.size(), 1e300);
  std::vector<std::vector<std::size_t>> incident(m.vertices.size());
  for (std::size_t f = 0; f < m.triangles.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto a = m.triangles[f][static_cast<std::size_t>(k)], b = m.triangles[f][static_cast<std::size_t>((k + 1) % 3)];
      const double e = glm::length(m.vertices[a] - m.vertices[b]);
      shortest[a] = std::min(shortest[a], e);
      shortest[b] = std::min(shortest[b], e);
      incident[a].push_back(f);
    }
  double worst_ratio = 0.0;
  for (std::size_t v = 0; v < m.vertices.size(); ++v) {
    const double d = glm::length(p.mesh.vertices[v] - m.vertices[v]);
    EXPECT_LE(d, 0.3 * shortest[v] * (1.0 + 1e-12));
    worst_ratio = std::max(worst_ratio, d / (0.3 * shortest[v]));
    double off = 1e300;  // distance to the nearest incident triangle's plane
    for (const auto f : incident[v]) {
      const auto& t = m.triangles[f];
      const glm::dvec3 n = glm::normalize(glm::cross(m.vertices[t[1]] - m.vertices[t[0]], m.vertices[t[2]] - m.vertices[t[0]]));
      off = std::min(off, std::abs(glm::dot(p.mesh.vertices[v] - m.vertices[v], n)));
    }
    EXPECT_LT(off, 1e-12 * (1.0 + shortest[v])) << v;
    EXPECT_EQ(p.source[v], p.mesh.vertices[v]);  // the jittered point is the template surface point
  }
  EXPECT_GT(worst_ratio, 0.8);
}

TEST(SyntheticPatient, NoiseHasItsSigma) {
  WarpOptions o = all_off();
  o.noise_sigma = 0.2;
  const auto p = make_patient(tmpl(), {"femur_l"}, o)[0];
  double s = 0.0, s2 = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < p.source.size(); ++i) {
    const glm::dvec3 d = p.mesh.vertices[i] - 1000.0 * p.source[i];
    for (int k = 0; k < 3; ++k) {
      s += d[k];
      s2 += d[k] * d[k];
      ++n;
    }
  }
  const double mean = s / static_cast<double>(n);
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(std::sqrt(s2 / static_cast<double>(n) - mean * mean), 0.2, 0.01);
}

TEST(SyntheticPatient, AllWarpsOnStayWithinTheSumOfTheirBounds) {
  WarpOptions o;  // the defaults, posed: undo the pose with the returned similarity
  o.min_vertices = 20000;
  Similarity full;
  const auto parts = make_patient(tmpl(), {"femur_r", "pelvis_l", "lumbar4"}, o, &full);
  EXPECT_GE(full.s, 850.0 - 1e-9);
  EXPECT_LE(full.s, 1150.0 + 1e-9);
  EXPECT_LE(glm::length(full.t), 500.0 + 1e-9);
  const double theta = 15.0 * std::numbers::pi / 180.0;
  for (const auto& p : parts) {
    EXPECT_GE(p.mesh.vertices.size(), 20000u);
    double r_max = 0.0;
    for (const auto& q : p.source) r_max = std::max(r_max, glm::length(q - p.warp.stretch_centre));
    const double noise_bound = 6.0 * 0.2 * std::sqrt(3.0) / full.s;  // metres
    for (std::size_t i = 0; i < p.source.size(); ++i) {
      const glm::dvec3 back = glm::transpose(full.R) * (p.mesh.vertices[i] - full.t) / full.s;
      double bound = 0.03 * p.warp.length + noise_bound + 0.10 * (r_max + 0.2 * p.warp.length);
      if (p.warp.anteversion) {
        const glm::dvec3 axis = glm::normalize(p.warp.head_centre - p.warp.knee_centre);
        const glm::dvec3 r = p.source[i] - p.warp.head_centre;
        bound += 2.0 * glm::length(r - glm::dot(r, axis) * axis) * std::sin(theta / 2.0);
      }
      ASSERT_LE(glm::length(back - p.source[i]), bound) << p.part << " vertex " << i;
    }
  }
}

TEST(SyntheticPatient, DeterministicPerSeedAndPart) {
  WarpOptions o;
  o.min_vertices = 3000;
  const auto a = make_patient(tmpl(), {"femur_l", "tibia_l"}, o);
  const auto b = make_patient(tmpl(), {"tibia_l"}, o);
  EXPECT_EQ(a[1].mesh.vertices, b[0].mesh.vertices);
  EXPECT_NE(a[0].warp.stretch_axis, a[1].warp.stretch_axis);  // each part its own draws
  o.seed = 2;
  const auto c = make_patient(tmpl(), {"tibia_l"}, o);
  EXPECT_NE(c[0].mesh.vertices, b[0].mesh.vertices);
  // A fixed draw, so a change of the random stream is seen (mt19937's output is standardised).
  Rng rng(5489u);
  EXPECT_EQ(rng.g(), 3499211612u);
}

void expect_truth_on_kept_side(const PatientPart& cut, const PatientPart& whole, auto kept) {
  for (const auto& t : cut.mesh.triangles)
    for (const auto v : t) ASSERT_LT(v, cut.mesh.vertices.size());
  ASSERT_EQ(cut.source.size(), cut.mesh.vertices.size());
  for (const auto& [name, idx] : whole.truth) {
    std::size_t expected = 0;
    for (const auto v : idx) expected += kept(whole.mesh.vertices[v]);
    const auto& got = cut.truth.at(name);
    EXPECT_EQ(got.size(), expected) << name;
    for (const auto v : got) {
      ASSERT_LT(v, cut.mesh.vertices.size()) << name;
      EXPECT_TRUE(kept(cut.mesh.vertices[v])) << name;
    }
  }
  // and a truth vertex is still the same point: its source is a source of the whole region
  for (const auto& [name, idx] : cut.truth) {
    std::set<std::tuple<double, double, double>> src;
    for (const auto v : whole.truth.at(name)) src.insert({whole.source[v].x, whole.source[v].y, whole.source[v].z});
    for (const auto v : idx) EXPECT_TRUE(src.count({cut.source[v].x, cut.source[v].y, cut.source[v].z})) << name;
  }
}

TEST(SyntheticPatient, CutAndHolesReindexTheTruth) {
  WarpOptions o;
  o.min_vertices = 8000;
  Similarity full;
  const auto whole = make_patient(tmpl(), {"femur_r"}, o, &full)[0];
  glm::dvec3 c(0.0);
  for (const auto& v : whole.mesh.vertices) c += v;
  c /= static_cast<double>(whole.mesh.vertices.size());
  const glm::dvec3 n = full.R * glm::normalize(glm::dvec3(0.0, 1.0, 0.3));  // up the femur, tilted
  PatientPart cut = whole;
  cut_by_plane(cut, c, n);
  EXPECT_LT(cut.mesh.vertices.size(), whole.mesh.vertices.size());
  expect_truth_on_kept_side(cut, whole, [&](glm::dvec3 v) { return glm::dot(v - c, n) >= 0.0; });
  // one side holds the head, the other the condyles: one of them empties
  EXPECT_TRUE(cut.truth.at("femur_head_r").empty() != cut.truth.at("femur_condyle_medial_r").empty());

  // and the other side (the indices of what stays shift the other way)
  PatientPart other = whole;
  cut_by_plane(other, c, -n);
  expect_truth_on_kept_side(other, whole, [&](glm::dvec3 v) { return glm::dot(v - c, -n) >= 0.0; });
  EXPECT_TRUE(other.truth.at("femur_head_r").empty() != cut.truth.at("femur_head_r").empty());

  PatientPart holed = whole;
  const auto& head = whole.truth.at("femur_head_r");
  const std::vector<glm::dvec3> centres{whole.mesh.vertices[head[0]], whole.mesh.vertices[head[head.size() / 2]],
                                        whole.mesh.vertices[0], whole.mesh.vertices[whole.mesh.vertices.size() / 3]};
  const double radius = 12.0;
  punch_holes(holed, centres, radius);
  EXPECT_LT(holed.truth.at("femur_head_r").size(), head.size());
  expect_truth_on_kept_side(holed, whole, [&](glm::dvec3 v) {
    for (const auto& q : centres)
      if (glm::length(v - q) <= radius) return false;
    return true;
  });
}

TEST(SyntheticPatient, SoupAndBinaryStlRoundTrip) {
  WarpOptions o;
  o.min_vertices = 3000;
  const auto p = make_patient(tmpl(), {"ulna_l"}, o)[0];
  const PatientPart soup = triangle_soup(p);
  ASSERT_EQ(soup.mesh.vertices.size(), 3 * p.mesh.triangles.size());
  for (const auto& [name, idx] : p.truth) {
    std::size_t corners = 0;
    const std::set<std::uint32_t> in(idx.begin(), idx.end());
    for (const auto& t : p.mesh.triangles)
      for (const auto v : t) corners += in.count(v);
    EXPECT_EQ(soup.truth.at(name).size(), corners) << name;
    for (const auto c : soup.truth.at(name)) EXPECT_TRUE(in.count(p.mesh.triangles[c / 3][c % 3]));
  }
  const auto path = std::filesystem::temp_directory_path() / ("osteon_synthetic_" + std::to_string(::getpid()) + ".stl");
  ASSERT_TRUE(save_stl_binary(soup.mesh, path));
  EXPECT_EQ(std::filesystem::file_size(path), 84 + 50 * soup.mesh.triangles.size());
  const auto back = load_mesh(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->vertices.size(), soup.mesh.vertices.size());
  ASSERT_EQ(back->triangles.size(), soup.mesh.triangles.size());
  for (std::size_t f = 0; f < back->triangles.size(); ++f) {
    const auto& t = back->triangles[f];
    ASSERT_EQ(t[0], 3 * f);
    ASSERT_EQ(t[1], 3 * f + 1);
    ASSERT_EQ(t[2], 3 * f + 2);
  }
  for (std::size_t i = 0; i < back->vertices.size(); ++i)
    for (int k = 0; k < 3; ++k)
      ASSERT_LE(std::abs(back->vertices[i][k] - soup.mesh.vertices[i][k]), 0x1.0p-24 * std::abs(soup.mesh.vertices[i][k]))
          << i;
}

TEST(SyntheticPatient, ResampledOpenSimFemurKeepsItsHipCentre) {
  const std::filesystem::path file = std::filesystem::path(OSTEON_SHARED_DATA) / "opensim" / "femur_r.obj";
  if (!std::filesystem::exists(file)) GTEST_SKIP() << file << " missing";
  const auto m = load_mesh(file);
  ASSERT_TRUE(m);
  RegionMap regions;
  auto& head = regions["femur_head"];  // the vertices within 30 mm of the origin (the hip centre)
  for (std::uint32_t v = 0; v < m->vertices.size(); ++v)
    if (glm::length(m->vertices[v]) < 0.03) head.push_back(v);
  ASSERT_GT(head.size(), 20u);
  WarpOptions o;
  o.min_vertices = 20000;
  Similarity applied;
  const auto p = resample(*m, regions, o, &applied);
  EXPECT_GE(p.mesh.vertices.size(), 20000u);
  EXPECT_GT(p.truth.at("femur_head").size(), 4 * head.size());
  const auto fit = fit_sphere(p.mesh.vertices, p.truth.at("femur_head"));
  ASSERT_TRUE(fit);
  EXPECT_LT(glm::length(fit->centre - applied.apply(glm::dvec3(0.0))), 1.5);  // mm: the fit's own 0.5 mm + noise
  EXPECT_NEAR(fit->radius / applied.s, 0.0233, 0.002);
}

}  // namespace
}  // namespace osteon::testing
