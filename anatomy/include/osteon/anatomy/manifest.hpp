#pragma once
// The anatomy manifest (format "osteon-anatomy/1"): meshes + labelled vertex regions.
//   {"format": "osteon-anatomy/1", "meshes": ["skeleton.obj"], "vertex_count": 5120,
//    "regions": {"femur_head_l": [12, 13, 14], "ilium_l": [400, 401]}}
// Mesh paths are relative to the manifest's folder; their vertices are concatenated in list
// order and indexed from 0. Optional "units": "m" (the default) or "mm": the length unit of the
// vertices (and so of the frames computed from them); what is metric by convention downstream
// (glTF export, the daemon's poses and /tf) converts with Anatomy::metres_per_unit().
// Fields not named here are ignored.
#include <osteon/anatomy/error.hpp>
#include <osteon/anatomy/mesh.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace osteon {

inline constexpr std::string_view kAnatomyFormat = "osteon-anatomy/1";

// The length unit of a manifest's vertices ("units": "m" | "mm").
enum class LengthUnit { metre, millimetre };
[[nodiscard]] std::string_view unit_name(LengthUnit u) noexcept;  // "m", "mm"
[[nodiscard]] double metres_per_unit(LengthUnit u) noexcept;      // 1, 0.001

using RegionMap = std::map<std::string, std::vector<std::uint32_t>, std::less<>>;

struct Anatomy {
  std::string source;                // manifest path (or "<builtin>") for messages
  Mesh mesh;                         // all meshes concatenated, in manifest order
  std::vector<std::string> mesh_files;
  std::vector<std::uint32_t> mesh_first_vertex;  // first global vertex index of each mesh
  RegionMap regions;                 // sorted, duplicate-free vertex indices per region
  LengthUnit units = LengthUnit::metre;  // the manifest's "units"; the vertices are in these

  [[nodiscard]] double metres_per_unit() const noexcept { return osteon::metres_per_unit(units); }
};

// Reads the manifest at `path` and the meshes it lists. Errors name the manifest (or mesh)
// file and, where one is at fault, the region; a total that differs from `vertex_count` is
// refused with a message that says "vertex count"; a "units" other than "m" or "mm" is refused
// naming the key 'units'.
[[nodiscard]] Result<Anatomy> load_anatomy(const std::filesystem::path& path);

// Parses manifest text; `source` names it in messages and `base_dir` resolves mesh paths.
[[nodiscard]] Result<Anatomy> parse_anatomy(std::string_view text, const std::string& source,
                                            const std::filesystem::path& base_dir);

// Checks every region's indices against the vertex count and sorts/deduplicates them.
[[nodiscard]] Result<void> validate_regions(Anatomy& anatomy);

// Writes a manifest for `anatomy` next to meshes already saved under `mesh_names`; "units" is
// written when it is not the default (metres), so a metre manifest reads as before.
[[nodiscard]] Result<void> save_manifest(const Anatomy& anatomy,
                                         const std::vector<std::string>& mesh_names,
                                         const std::filesystem::path& path);

}  // namespace osteon
