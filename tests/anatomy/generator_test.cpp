#include "test_util.hpp"

namespace {
using osteon::test::expect_near_vec;
using osteon::test::TempDir;

TEST(Generator, EveryRegionOfTheExampleRecipesIsLabelledWithItsAnalyticCentre) {
  const auto sk = osteon::generate_skeleton();
  EXPECT_EQ(sk.regions.size(), 48u);  // the seed's 36, and with-head.json's 12 (head, two feet)
  for (const auto& r : sk.regions) {
    const auto& idx = sk.anatomy.regions.at(r.name);
    ASSERT_FALSE(idx.empty()) << r.name;
    if (r.sphere) {
      for (auto v : idx) EXPECT_NEAR(glm::length(sk.anatomy.mesh.vertices[v] - r.centre), r.radii.x, 1e-15);
      EXPECT_LT(idx.size(), r.mesh_vertex_count);  // a cap, not the whole sphere
    } else {
      EXPECT_EQ(idx.size(), r.mesh_vertex_count);
      expect_near_vec(osteon::barycentre(sk.anatomy.mesh.vertices, idx), r.centre, 1e-15, r.name);
    }
  }
}

TEST(Generator, EachRegionIsAClosedMesh) {
  const auto sk = osteon::generate_skeleton({.target_vertices = 3000});
  // Closed: every edge is shared by exactly two triangles, with opposite orientation.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (const auto& t : sk.anatomy.mesh.triangles)
    for (int e = 0; e < 3; ++e) ++edges[{t[static_cast<std::size_t>(e)], t[static_cast<std::size_t>((e + 1) % 3)]}];
  for (const auto& [e, n] : edges) {
    EXPECT_EQ(n, 1);
    EXPECT_EQ(edges.count({e.second, e.first}), 1u);
  }
}

TEST(Generator, VertexCountFollowsTheTarget) {
  for (std::size_t target : {5000u, 50000u, 200000u}) {
    const auto sk = osteon::generate_skeleton({.target_vertices = target});
    const double n = static_cast<double>(sk.anatomy.mesh.vertices.size());
    EXPECT_GT(n, 0.8 * static_cast<double>(target));
    EXPECT_LT(n, 1.25 * static_cast<double>(target));
  }
}

TEST(Generator, WrittenFilesGiveTheSameFramesInEveryFormat) {
  TempDir dir;
  osteon::GeneratorOptions go;
  go.jitter = 0.01;
  go.target_vertices = 8000;
  const auto sk = osteon::generate_skeleton(go);
  auto ref = osteon::compute_frames(sk.anatomy, osteon::builtin_recipe());
  ASSERT_TRUE(ref);
  for (const char* ext : {".obj", ".ply", ".stl"}) {
    auto manifest = osteon::write_skeleton(sk, dir.path() / (std::string("m") + ext), ext);
    ASSERT_TRUE(manifest) << manifest.error().message;
    auto a = osteon::load_anatomy(*manifest);
    ASSERT_TRUE(a) << a.error().message;
    auto f = osteon::compute_frames(*a, osteon::builtin_recipe());
    ASSERT_TRUE(f) << f.error().message;
    // OBJ is exact (17 digits); PLY and STL pass through assimp's float storage; STL corners
    // weight each vertex by its valence, which on the UV meshes moves barycentres slightly.
    const double tol = std::string(ext) == ".obj" ? 1e-15 : (std::string(ext) == ".ply" ? 1e-6 : 2e-3);
    for (std::size_t i = 0; i < f->size(); ++i) {
      expect_near_vec((*f)[i].frame.centre, (*ref)[i].frame.centre, tol, std::string(ext) + " " + (*f)[i].name);
      EXPECT_LT(osteon::test::angle_deg((*f)[i].frame.y, (*ref)[i].frame.y), std::string(ext) == ".stl" ? 0.5 : 1e-4);
    }
  }
}

}  // namespace
