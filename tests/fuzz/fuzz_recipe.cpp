// Bone recipes on arbitrary text, then frames on the built-in model with whatever parses.
#include "fuzz_common.hpp"

#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>

#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const osteon::Anatomy anatomy = osteon::generate_skeleton({.target_vertices = 600, .jitter = 0.01}).anatomy;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto r = osteon::parse_recipe(text, "fuzz-recipe.json");
  if (!r) return 0;
  OSTEON_FUZZ_CHECK(!r->bones.empty());
  auto f = osteon::compute_frames(anatomy, *r);
  if (f) {
    OSTEON_FUZZ_CHECK(f->size() == r->bones.size());
    for (std::size_t i = 0; i < f->size(); ++i) {
      OSTEON_FUZZ_CHECK(osteon::orthonormality_error((*f)[i].frame) < 1e-9);
      OSTEON_FUZZ_CHECK((*f)[i].parent_index < static_cast<int>(i));  // parents first
    }
  }
  return 0;
}
