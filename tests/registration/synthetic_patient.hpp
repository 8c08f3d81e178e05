#pragma once
// Synthetic patients with known truth, for registration tests (test support, not registration).
// A labelled template (metres, osteon world frame: +X the patient's right, +Y up, +Z back) is
// cut into its parts, each part subdivided (every triangle into 4 at its edge midpoints), its
// vertices jittered along the surface, warped (femoral anteversion, an anisotropic stretch and a
// smooth non-rigid field, all in the template's frame), posed by one similarity for the whole
// body, scaled to patient units (mm) and noised. The template's regions ride along: a midpoint
// is in a region iff both ends of its edge are, so `truth` indexes the patient mesh.
// Deterministic everywhere: mt19937 raw output only, our own uniform / normal.
#include <osteon/anatomy/error.hpp>
#include <osteon/anatomy/generator.hpp>
#include <osteon/anatomy/manifest.hpp>
#include <osteon/anatomy/mesh.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

namespace osteon::testing {

// point_out = s * R * p + t
struct Similarity {
  glm::dmat3 R{1.0};
  glm::dvec3 t{0.0};
  double s = 1.0;
  [[nodiscard]] glm::dvec3 apply(glm::dvec3 p) const { return s * (R * p) + t; }
  [[nodiscard]] glm::dvec3 apply_direction(glm::dvec3 d) const { return R * d; }
};

// What was done to one part (template frame, metres), so tests can check the bounds.
struct PartWarp {
  double length = 0.0;             // largest bounding-box extent of the template part
  glm::dvec3 stretch_centre{0.0};  // the stretch: p += stretch * dot(p - centre, axis) * axis
  glm::dvec3 stretch_axis{1.0, 0.0, 0.0};
  bool anteversion = false;        // femur parts only
  glm::dvec3 head_centre{0.0};     // sphere fit of femur_head_X (the axis passes through it)
  glm::dvec3 knee_centre{0.0};     // midpoint of the condyles' barycentres
  double anteversion_rad = 0.0;    // signed angle about normalize(head - knee) at weight 1
};

struct PatientPart {
  std::string part;   // template part name (mesh stem)
  Mesh mesh;          // patient units, scan frame
  RegionMap truth;    // the template's regions carried through subdivision + warp (indices into mesh)
  // Per vertex: its point on the template's surface (template frame, metres: after subdivision
  // and jitter, before any warp). The dense correspondence a registration should find.
  std::vector<glm::dvec3> source;
  PartWarp warp;
};

struct WarpOptions {
  std::uint32_t seed = 1;
  double units_per_metre = 1000.0;      // mm
  std::size_t min_vertices = 20000;     // subdivide (each triangle into 4 at edge midpoints) until at least this many
  double smooth_fraction = 0.03;        // smooth non-rigid field, max displacement as a fraction of the part's length
  double stretch = 0.10;                // anisotropic stretch of 10 % along one random axis per part
  double femur_anteversion_deg = 15.0;  // femur parts only: the proximal femur twisted about the shaft axis
  double noise_sigma = 0.2;             // isotropic Gaussian noise, patient units (mm), after everything
  double jitter = 0.3;                  // tangential jitter of each vertex, fraction of the local edge length
  bool random_pose = true;              // one random similarity for the whole body: any rotation (uniform on SO(3)), translation up to 500 mm, scale 0.85..1.15
  // When set, this body similarity (template metres -> metres, before the unit scale) instead
  // of the random or identity one.
  std::optional<Similarity> pose;
};

// The named parts of `tmpl` (all parts together share the one body similarity, so cross-bone
// frames keep their meaning; each part gets its own smooth field, stretch and (femur)
// anteversion). A part's random draws depend on the seed and its name only, not on which other
// parts are asked for. `applied` (optional): template metres -> patient units.
std::vector<PatientPart> make_patient(const Anatomy& tmpl, const std::vector<std::string>& parts,
                                      const WarpOptions& options, Similarity* applied = nullptr);

// All parts concatenated into one Anatomy (regions merged with offsets; mesh_files set to
// "<part>" names), for compute_frames on the truth.
Anatomy truth_anatomy(const std::vector<PatientPart>& parts);

// Any mesh (e.g. an OpenSim mesh with no labels) in a random pose, scaled to mm, subdivided to
// min_vertices, jittered, noised (no warps); returns the applied similarity (point_out = s*R*p + t,
// s including units_per_metre) so a test can map known joint centres. Honours options.pose.
PatientPart resample(const Mesh& m, const RegionMap& regions, const WarpOptions& options,
                     Similarity* applied);

// Scan defects, each re-indexing the truth regions (a region may become empty) and `source`:
// keep vertices with dot(v - point, normal) >= 0 and the triangles whose 3 corners are kept.
void cut_by_plane(PatientPart& part, glm::dvec3 point, glm::dvec3 normal);
// drop the vertices within `radius` of any centre and every triangle using one.
void punch_holes(PatientPart& part, const std::vector<glm::dvec3>& centres, double radius);
// Keeps the vertices with keep[v] != 0 (in order) and the triangles whose 3 corners are kept.
void keep_vertices(PatientPart& part, const std::vector<char>& keep);

// STL-like: every triangle its own 3 vertices (triangle f's corners are vertices 3f, 3f+1, 3f+2).
Mesh triangle_soup(const Mesh& m);
// The regions of `m` on triangle_soup(m): every corner that is one of a region's vertices.
RegionMap soup_regions(const Mesh& m, const RegionMap& regions);
// Both at once (source carried to the corners).
PatientPart triangle_soup(const PatientPart& part);

// Binary little-endian STL (save_mesh does OBJ / PLY only); coordinates rounded to float.
[[nodiscard]] Result<void> save_stl_binary(const Mesh& m, const std::filesystem::path& path);

// ---- building blocks (used above; public for tests) ----

// One level: every triangle into 4 at its edge midpoints. Old vertices keep their indices;
// midpoints follow in order of first use. Regions: a midpoint is in iff both ends are.
void subdivide(Mesh& m, RegionMap& regions);
// Levels until m has at least min_vertices (none if it already has); returns the level count.
int subdivide_until(Mesh& m, RegionMap& regions, std::size_t min_vertices);

// One part of an anatomy (by mesh stem) as its own mesh, regions re-indexed (only the regions
// with vertices in the part, only those vertices).
struct TemplatePart {
  Mesh mesh;
  RegionMap regions;
};
[[nodiscard]] std::optional<TemplatePart> extract_part(const Anatomy& tmpl, std::string_view part);
// The part names (mesh stems) of an anatomy, in mesh order.
[[nodiscard]] std::vector<std::string> part_names(const Anatomy& tmpl);

// A stand-in for data/template/template.json: generate_skeleton's regions grouped into the
// template's 21 parts (pelvis_r/_l <- ilium, sacrum <- pelvis, lumbar4 <- l4_body, lumbar2 <-
// lumbar_spine, ribcage <- ribs*, clavicle, scapula, humerus, ulna, femur, tibia per side;
// 18 parts: no lumbar1/3/5), mesh_files "<part>.obj". The seed's 13 bone frames of it equal
// those of generate_skeleton().anatomy (the same vertices, grouped).
[[nodiscard]] Anatomy generated_template(const GeneratorOptions& options = {.head_and_feet = false});
// data/template/template.json if it exists (throws if it does not load), else generated_template().
[[nodiscard]] Anatomy load_template_or_generated(const std::filesystem::path& source_dir, bool* is_real = nullptr);

// Deterministic random numbers from mt19937's raw output.
struct Rng {
  std::mt19937 g;
  explicit Rng(std::uint32_t seed) : g(seed) {}
  double uniform();            // [0, 1), 53 bits
  double normal();             // standard normal (Box-Muller)
  glm::dvec3 unit_vector();    // uniform on the sphere
  glm::dmat3 rotation();       // uniform on SO(3) (Shoemake)
};
// The seed for one part: mixes the seed with the part's name (FNV-1a).
[[nodiscard]] std::uint32_t part_seed(std::uint32_t seed, std::string_view part);
// The random body similarity make_patient uses for `seed` (metres; before units_per_metre).
[[nodiscard]] Similarity random_body_pose(std::uint32_t seed);

}  // namespace osteon::testing
