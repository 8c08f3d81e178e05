// Mesh readers on arbitrary bytes. OSTEON_FUZZ_EXT (".obj", ".ply", ".stl") picks the reader.
#include "fuzz_common.hpp"

#include <osteon/anatomy/mesh.hpp>

#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto p = osteon::fuzz::write_file(std::string("input") + OSTEON_FUZZ_EXT, data, size);
  auto m = osteon::load_mesh(p);
  if (m) {
    OSTEON_FUZZ_CHECK(!m->vertices.empty());
    for (const auto& v : m->vertices) OSTEON_FUZZ_CHECK(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z));
    for (const auto& t : m->triangles)
      for (auto i : t) OSTEON_FUZZ_CHECK(i < m->vertices.size());
  } else {
    OSTEON_FUZZ_CHECK(!m.error().message.empty());
  }
  return 0;
}
