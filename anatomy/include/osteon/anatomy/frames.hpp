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
  // A partial anatomy (a knee, a hip): compute every bone whose regions are all present (in the
  // manifest and non-empty), counting the centre regions of the bones its primary target names
  // ("to": {"bone"} or {"midpoint"}), and skip the others (FrameSet::skipped) instead of failing
  // on the first missing region. At least one bone must be computed. A geometric error in a bone
  // whose regions are all present is still an error.
  bool allow_partial = false;
  // These bones must be computed: an error names the bone and the regions it lacks. A name not in
  // the recipe is an error (in either mode).
  std::vector<std::string> required_bones;
};

struct BoneFrame {
  std::string name;
  std::optional<std::string> parent;
  int parent_index = -1;  // index into the result; parent before child. Partial: the nearest
                          // computed ancestor (-1: none), while `parent` stays the recipe's
  Frame frame;            // world frame and units of the anatomy
  std::optional<SphereFit> fit;  // for sphere-fit centres
  bool robust = false;
  std::size_t region_vertices = 0;   // vertices of all regions this bone uses
  std::size_t repaired_vertices = 0; // robust mode: of those, judged misplaced and repaired
};

// A bone FrameOptions::allow_partial left out, and the regions it lacks (missing from the
// manifest or empty), in the order its definition uses them.
struct SkippedBone {
  std::string bone;
  std::vector<std::string> missing;
};

struct FrameSet {
  std::vector<BoneFrame> bones;      // the computed bones, parent before child
  std::vector<SkippedBone> skipped;  // recipe order; empty unless options.allow_partial
};

// Every bone of the recipe (or, with options.allow_partial, every bone that can be computed).
[[nodiscard]] Result<FrameSet> compute_available_frames(const Anatomy& anatomy, const Recipe& recipe,
                                                        const FrameOptions& options = {});

// compute_available_frames(...).bones.
[[nodiscard]] Result<std::vector<BoneFrame>> compute_frames(const Anatomy& anatomy,
                                                            const Recipe& recipe,
                                                            const FrameOptions& options = {});

// JSON with 17 significant digits: {"bones": [{"name", "parent", "centre", "x", "y", "z",
// "fit"?: {"radius", "rms", "max_residual", "cap_half_angle_deg", "points"}, "robust"?: {...}}]}
[[nodiscard]] std::string frames_to_json(const std::vector<BoneFrame>& bones);
// The same, and when a bone was skipped a top-level "skipped": [{"bone", "missing": [...]}]
// (nothing skipped: exactly frames_to_json(frames.bones)).
[[nodiscard]] std::string frames_to_json(const FrameSet& frames);

// The frames as the real-time core's load-time input (osteon::build_skeleton_model), positions
// multiplied by `metres_per_unit` (the core works in metres: Anatomy::metres_per_unit()). Each
// bone's parent is its `parent` when that bone is in `bones`, else (a partial result whose
// parent was skipped) the nearest computed ancestor (parent_index), else none: every parent
// named exists.
[[nodiscard]] std::vector<BoneRest> to_bone_rest(const std::vector<BoneFrame>& bones, double metres_per_unit = 1.0);

// The rig (channels, joints: TOML, docs/rig-config.md) of the built-in generic mannequin,
// matching the seed's 13 bones: examples/builtin-rig.toml.
[[nodiscard]] std::string_view builtin_rig_text() noexcept;

// A readable table for people (stderr of `osteon frames`).
[[nodiscard]] std::string frames_summary(const std::vector<BoneFrame>& bones);
// One line per skipped bone: "skipped <bone>: missing region(s) a, b".
[[nodiscard]] std::string skipped_summary(const std::vector<SkippedBone>& skipped);

}  // namespace osteon
