#pragma once
// Bone frames from a labelled anatomy and a recipe, exactly as the seed defines them:
// centre (pooled barycentre or sphere fit), primary axis towards its target, secondary axis
// from-regions -> to-regions projected orthogonal to the primary (Gram-Schmidt), third axis
// the right-handed cross product.
#include <osteon/anatomy/geometry.hpp>
#include <osteon/anatomy/manifest.hpp>
#include <osteon/anatomy/recipe.hpp>
#include <osteon/anatomy/robust.hpp>
#include <osteon/rt_core/frame.hpp>
#include <osteon/rt_core/skeleton_model.hpp>

#include <optional>
#include <string>
#include <vector>

namespace osteon {

struct FrameOptions {
  bool robust = false;  // default for bones whose recipe does not say; the seed's plain estimators
  RepairOptions repair;
};

struct BoneFrame {
  std::string name;
  std::optional<std::string> parent;
  int parent_index = -1;  // index into the result; parent before child
  Frame frame;            // world frame and units of the anatomy
  std::optional<SphereFit> fit;  // for sphere-fit centres
  bool robust = false;
  std::size_t region_vertices = 0;   // vertices of all regions this bone uses
  std::size_t repaired_vertices = 0; // robust mode: of those, judged misplaced and repaired
};

[[nodiscard]] Result<std::vector<BoneFrame>> compute_frames(const Anatomy& anatomy,
                                                            const Recipe& recipe,
                                                            const FrameOptions& options = {});

// JSON with 17 significant digits: {"bones": [{"name", "parent", "centre", "x", "y", "z",
// "fit"?: {"radius", "rms", "max_residual", "cap_half_angle_deg", "points"}, "robust"?: {...}}]}
[[nodiscard]] std::string frames_to_json(const std::vector<BoneFrame>& bones);

// The frames as the real-time core's load-time input (osteon::build_skeleton_model).
[[nodiscard]] std::vector<BoneRest> to_bone_rest(const std::vector<BoneFrame>& bones);

// The rig (channels, joints: TOML, docs/rig-config.md) of the built-in generic mannequin,
// matching the seed's 13 bones: examples/builtin-rig.toml.
[[nodiscard]] std::string_view builtin_rig_text() noexcept;

// A readable table for people (stderr of `osteon frames`).
[[nodiscard]] std::string frames_summary(const std::vector<BoneFrame>& bones);

}  // namespace osteon
