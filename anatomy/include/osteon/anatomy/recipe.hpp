#pragma once
// Bone recipes as data (format "osteon-recipe/1", documented in docs/recipe-format.md):
// for each bone its parent, how its rotation centre is computed, the primary axis target,
// the secondary axis (from-regions -> to-regions, projected orthogonal to the primary), which
// axis is the cross product, and the side rule. The built-in recipe reproduces the 13 bones of
// the seed (bone-frames-supplementary.md, sections 2-9).
#include <osteon/anatomy/error.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace osteon {

inline constexpr std::string_view kRecipeFormat = "osteon-recipe/1";

enum class Axis { x = 0, y = 1, z = 2 };
[[nodiscard]] char axis_name(Axis a) noexcept;

enum class CentreKind { barycentre, sphere_fit };
enum class TargetKind { bone, midpoint, barycentre };
enum class Side { none, left, right };

struct CentreRule {
  CentreKind kind = CentreKind::barycentre;
  std::vector<std::string> regions;  // pooled: the mean (or sphere) over all their vertices together
};

struct TargetRule {
  TargetKind kind = TargetKind::bone;
  std::vector<std::string> names;  // bone (1), midpoint (bones, >= 2) or barycentre (regions)
};

struct SecondaryRule {
  Axis axis = Axis::x;
  std::vector<std::string> from;  // regions; as written for the left side (or for side "none")
  std::vector<std::string> to;
  bool reverse_on_right = false;  // "on_right": "reverse": the right side swaps from and to
};

struct BoneRecipe {
  std::string name;
  std::optional<std::string> parent;  // nullopt: a root
  CentreRule centre;
  Axis primary_axis = Axis::y;
  TargetRule primary_target;
  SecondaryRule secondary;
  Axis cross = Axis::z;  // the right-handed completion: z = x*y, x = y*z, y = z*x
  Side side = Side::none;
  std::optional<bool> robust;  // per-bone override of the --robust option

  // The secondary axis regions after the side rule (swapped for a right bone that reverses).
  [[nodiscard]] const std::vector<std::string>& secondary_from() const noexcept;
  [[nodiscard]] const std::vector<std::string>& secondary_to() const noexcept;
};

struct Recipe {
  std::string source;                  // file name or "<builtin recipe>" for messages
  double min_cap_half_angle_deg = 30.0;  // sphere fits on smaller caps are refused
  double min_secondary_angle_deg = 1.0;  // secondary closer than this to the primary is refused
  std::vector<BoneRecipe> bones;       // parent before child (validated, stably reordered)
};

// Parses recipe JSON. Sided templates ("sides": ["l", "r"]) expand "{side}" in every name.
// Validates: unique names, known and acyclic parents, known target bones, distinct axes.
[[nodiscard]] Result<Recipe> parse_recipe(std::string_view text, const std::string& source);
[[nodiscard]] Result<Recipe> load_recipe(const std::filesystem::path& path);

// The seed's 13 bones (hips, lower_spine, chest, shoulder/upper_arm/forearm/thigh/shin _l/_r).
[[nodiscard]] std::string_view builtin_recipe_text() noexcept;
[[nodiscard]] const Recipe& builtin_recipe();

}  // namespace osteon
