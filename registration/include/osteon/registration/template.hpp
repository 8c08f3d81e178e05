#pragma once
// The generic labelled model ("the template") that registration carries onto a patient: an
// ordinary osteon-anatomy/1 manifest whose meshes are its parts (a part is named by its mesh
// file's stem: femur_r.obj is part femur_r) and whose optional "skin" ranges give each part's
// bone. Any labelled manifest can serve; the shipped one is data/template/ (docs/template.md).
#include <osteon/anatomy/manifest.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace osteon::registration {

struct TemplatePart {
  std::string name;             // the mesh file's stem
  std::string bone;             // from the manifest's skin ranges; empty when it has none
  std::uint32_t first_vertex = 0;
  std::uint32_t vertex_count = 0;
  std::vector<std::uint32_t> triangles;  // indices into anatomy.mesh.triangles of this part
};

struct Template {
  Anatomy anatomy;                 // labelled; in the manifest's units
  double metres_per_unit = 1.0;    // from the manifest's "units" ("m" when absent)
  std::vector<TemplatePart> parts;

  [[nodiscard]] const TemplatePart* find(std::string_view part) const noexcept;
  // The part of the other side (femur_l for femur_r), when the template has it.
  [[nodiscard]] const TemplatePart* other_side(std::string_view part) const noexcept;
  [[nodiscard]] std::string part_names() const;  // "a, b, c" for messages
};

// Reads a template manifest (errors name the file, and the part or key at fault). Two meshes
// with one stem are refused: a part must be named once.
[[nodiscard]] Result<Template> load_template(const std::filesystem::path& manifest);

// The shipped generic template's manifest: $OSTEON_TEMPLATE_DIR/template.json when that is set,
// else the installed share/osteon/template/template.json, else the source tree's (builds run
// from their build folder).
[[nodiscard]] std::filesystem::path generic_template_path();

}  // namespace osteon::registration
