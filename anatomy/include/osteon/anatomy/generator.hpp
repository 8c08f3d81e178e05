#pragma once
// The built-in generic model: a synthetic, anatomically placed, labelled full skeleton with
// a closed mesh per region and analytic ground truth. World frame: patient standing in the
// anatomical pose, +X to the patient's right, +Y up, +Z to the back; metres times `scale`.
// Each region is a closed UV ellipsoid whose vertex barycentre is exactly its centre; the
// femoral and humeral heads are spheres whose labelled vertices are an articular cap.
#include <osteon/anatomy/manifest.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace osteon {

struct GeneratorOptions {
  std::size_t target_vertices = 24000;  // total, distributed by region surface area
  double scale = 1.0;                   // uniform scale of the whole patient
  double jitter = 0.0;                  // each region centre moved by up to this per axis
  std::uint32_t seed = 1;               // for jitter and region orientations
  // The regions of examples/recipes/with-head.json's head and feet (skull_base, ear_l, talus_l,
  // ...). false: the seed's 36 regions only, exactly the model before those were added (the
  // robustness figures of the README were measured on it).
  bool head_and_feet = true;
};

struct GeneratedRegion {
  std::string name;
  glm::dvec3 centre{0.0};       // analytic: barycentre of the ellipsoid / centre of the sphere
  glm::dvec3 radii{0.0};
  bool sphere = false;          // a head: labelled vertices are a cap of this sphere
  double cap_half_angle_deg = 0.0;
  std::uint32_t first_vertex = 0;  // the region's closed mesh occupies [first, first + count)
  std::uint32_t mesh_vertex_count = 0;
};

struct GeneratedSkeleton {
  Anatomy anatomy;                      // source "<builtin>"
  std::vector<GeneratedRegion> regions; // every region the example recipes use (seed.json, with-head.json)
  [[nodiscard]] const GeneratedRegion& region(std::string_view name) const;
};

[[nodiscard]] GeneratedSkeleton generate_skeleton(const GeneratorOptions& options = {});

// Simulated misregistration, for robustness studies: in every region, `fraction` of its
// vertices (chosen at random) are moved. `scatter`: each moved vertex by an independent
// offset, uniform in [-max_offset, max_offset] per axis. `biased`: per region one random
// sign per axis, each moved vertex by that sign times a uniform magnitude in [0, max_offset]
// per axis (a patch that slid one way, which biases plain estimators most).
enum class MisregistrationMode { scatter, biased };
struct MisregistrationOptions {
  double fraction = 0.2;
  double max_offset = 0.05;
  MisregistrationMode mode = MisregistrationMode::biased;
  std::uint32_t seed = 1;
};
// Returns the number of vertices moved.
std::size_t simulate_misregistration(Anatomy& anatomy, const MisregistrationOptions& options);

// Writes `<dir>/skeleton<ext>` (ext .obj, .ply or .stl) and `<dir>/anatomy.json`.
// For .stl the regions are re-indexed to STL's corner vertices (3f, 3f+1, 3f+2).
[[nodiscard]] Result<std::filesystem::path> write_skeleton(const GeneratedSkeleton& skeleton,
                                                           const std::filesystem::path& dir,
                                                           std::string_view ext = ".obj");

}  // namespace osteon
