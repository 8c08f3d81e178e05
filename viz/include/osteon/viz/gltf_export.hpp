#pragma once
// The frames as a glTF 2.0 binary (.glb): the anatomy's mesh as one skinned mesh (every vertex
// bound rigidly to one bone), the bones as a node hierarchy at their rest frames, a skin with
// inverse bind matrices and, from recorded poses, an animation. Load-time tool; may allocate.
//
// glTF conventions used: node i is bone i of the frames (parent before child), the mesh node
// comes last; each bone node's TRS is its rest transform relative to its parent's frame;
// quaternions are written [x, y, z, w] (glTF's order; osteon's poses are [w, x, y, z]);
// units metres (the anatomy's mesh and rest frames converted by Anatomy::metres_per_unit(), the
// manifest's "units"; recorded poses are metres, as the daemon publishes them); axes the
// anatomy's (the built-in patient faces -Z, glTF's front is +Z).
#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/manifest.hpp>
#include <osteon/anatomy/recipe.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace osteon {

// ---- recorded poses: JSON lines, one object per cycle ----
//   {"seq": 0, "t": 0.0, "bones": [{"name": "hips", "position": [x, y, z],
//                                   "rotation": [w, x, y, z], "flags": []}]}
// position: world position of the bone's rotation centre; rotation: world orientation.
struct RecordedBonePose {
  std::string name;
  glm::dvec3 position{0.0};
  glm::dquat orientation{1.0, 0.0, 0.0, 0.0};
};

struct PoseRecord {
  std::int64_t seq = 0;
  double t = 0.0;  // seconds
  std::vector<RecordedBonePose> bones;
};

// Errors name the source and the line. Rotations are normalised (a zero or non-finite one is
// refused); times must increase strictly; blank lines are skipped.
[[nodiscard]] Result<std::vector<PoseRecord>> parse_poses(std::string_view text, const std::string& source);
[[nodiscard]] Result<std::vector<PoseRecord>> load_poses(const std::filesystem::path& path);

// ---- which vertex moves with which bone ----
// The manifest's optional "skin": {"<bone>": [[first, last], ...]} (inclusive vertex ranges).
using SkinRanges = std::map<std::string, std::vector<std::pair<std::uint32_t, std::uint32_t>>, std::less<>>;

// Reads "skin" from the manifest at `path` (nullopt when the field is absent).
[[nodiscard]] Result<std::optional<SkinRanges>> load_skin_ranges(const std::filesystem::path& path);

// For every vertex, the index (into `frames`) of its bone: the skin ranges first (bones must
// exist, ranges must lie in the mesh and not overlap between bones); else the bone whose recipe
// regions hold it (its centre regions before any bone's primary-target regions, before any
// secondary-axis regions; in recipe order within each); else the nearest bone centre.
[[nodiscard]] Result<std::vector<std::uint16_t>> assign_vertices(const Anatomy& anatomy, const Recipe& recipe,
                                                                 const std::vector<BoneFrame>& frames,
                                                                 const SkinRanges* skin = nullptr);

// Writes the .glb. `vertex_bone` from assign_vertices; `poses` may be empty (no animation),
// otherwise every record must hold every bone (unknown bones are refused) and the animation
// has one translation and one rotation channel per bone, keyed at t - poses[0].t seconds.
// `poses_source` names the poses in messages.
[[nodiscard]] Result<void> write_glb(const Anatomy& anatomy, const std::vector<BoneFrame>& frames,
                                     std::span<const std::uint16_t> vertex_bone,
                                     std::span<const PoseRecord> poses, const std::filesystem::path& out,
                                     const std::string& poses_source = "poses");

}  // namespace osteon
