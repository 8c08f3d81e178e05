// The anatomy manifest on arbitrary text, then frames of the seed's recipe on whatever loads.
#include "fuzz_common.hpp"

#include <osteon/anatomy/frames.hpp>

#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool mesh_written = [] {
    // A small mesh the manifests can name: a tetrahedron and an octahedron's vertices.
    const std::string obj =
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 2 0 0\nv -2 0 0\nv 0 2 0\nv 0 -2 0\nv 0 0 2\nv 0 0 -2\n"
        "f 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\nf 5 7 9\nf 6 8 10\n";
    std::ofstream(osteon::fuzz::scratch() / "skeleton.obj") << obj;
    return true;
  }();
  (void)mesh_written;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto a = osteon::parse_anatomy(text, "fuzz.json", osteon::fuzz::scratch());
  if (!a) return 0;
  for (const auto& [name, idx] : a->regions)
    for (auto v : idx) OSTEON_FUZZ_CHECK(v < a->mesh.vertices.size());
  for (bool robust : {false, true}) {
    auto f = osteon::compute_frames(*a, osteon::builtin_recipe(), {.robust = robust});
    if (f)
      for (const auto& b : *f) OSTEON_FUZZ_CHECK(osteon::orthonormality_error(b.frame) < 1e-9);
  }
  return 0;
}
