// Writes a synthetic patient (tests/registration/synthetic_patient.hpp: every part of a
// template, warped, posed, mm, noised) as one PLY per part, for the glTF-Validator test.
//   osteon_test_make_patient TEMPLATE.json OUT_DIR MIN_VERTICES_PER_PART
#include "synthetic_patient.hpp"

#include <osteon/anatomy/manifest.hpp>
#include <osteon/anatomy/mesh.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s TEMPLATE.json OUT_DIR MIN_VERTICES_PER_PART\n", argv[0]);
    return 2;
  }
  auto tmpl = osteon::load_anatomy(argv[1]);
  if (!tmpl) {
    std::fprintf(stderr, "%s\n", tmpl.error().message.c_str());
    return 2;
  }
  osteon::testing::WarpOptions w;
  w.min_vertices = static_cast<std::size_t>(std::strtoul(argv[3], nullptr, 10));
  const std::filesystem::path out = argv[2];
  std::filesystem::create_directories(out);
  for (const auto& p : osteon::testing::make_patient(*tmpl, osteon::testing::part_names(*tmpl), w)) {
    if (auto ok = osteon::save_mesh(p.mesh, out / (p.part + ".ply")); !ok) {
      std::fprintf(stderr, "%s\n", ok.error().message.c_str());
      return 1;
    }
    std::printf("%s.ply %zu\n", p.part.c_str(), p.mesh.vertices.size());
  }
  return 0;
}
