#include "test_util.hpp"

#include <osteon/anatomy/mesh.hpp>

#include <cstring>

namespace {
using osteon::test::TempDir;

TEST(MeshObj, KeepsVerticesExactlyAsStoredIncludingUnreferencedAndDuplicates) {
  TempDir dir;
  const auto p = dir.write("a.obj",
                           "# comment\nv 0.1 0.2 0.30000000000000004\nv 1 0 0\nv 9 9 9\nv 1 0 0\n"
                           "v 0 1 0\nf 1 2 5\nf 4 5 1\n");
  auto m = osteon::load_mesh(p);
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_EQ(m->vertices.size(), 5u);
  EXPECT_EQ(m->vertices[0].z, 0.30000000000000004);  // double precision kept
  EXPECT_EQ(m->vertices[2], glm::dvec3(9, 9, 9));    // unreferenced vertex kept in place
  EXPECT_EQ(m->vertices[3], glm::dvec3(1, 0, 0));    // duplicate position not merged
  ASSERT_EQ(m->triangles.size(), 2u);
  EXPECT_EQ(m->triangles[1], (std::array<std::uint32_t, 3>{3, 4, 0}));
}

TEST(MeshObj, QuadsAreFannedIntoTriangles) {
  TempDir dir;
  auto m = osteon::load_mesh(dir.write("q.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"));
  ASSERT_TRUE(m);
  EXPECT_EQ(m->triangles.size(), 2u);
}

TEST(MeshObj, MalformedCoordinateNamesFileAndLine) {
  TempDir dir;
  auto m = osteon::load_mesh(dir.write("bad.obj", "v 0 0 0\nv 1 zero 0\n"));
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("bad.obj:2"), std::string::npos) << m.error().message;
}

TEST(MeshObj, NanCoordinateIsRefused) {
  TempDir dir;
  auto m = osteon::load_mesh(dir.write("nan.obj", "v 0 0 0\nv 1 nan 0\n"));
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("non-finite"), std::string::npos) << m.error().message;
  EXPECT_NE(m.error().message.find("nan.obj:2"), std::string::npos) << m.error().message;
}

TEST(MeshObj, FaceIndexOutOfRangeIsRefused) {
  TempDir dir;
  auto m = osteon::load_mesh(dir.write("f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"));
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("f.obj"), std::string::npos);
}

TEST(MeshObj, EmptyFileHasNoVertices) {
  TempDir dir;
  auto m = osteon::load_mesh(dir.write("e.obj", "# nothing\n"));
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("no vertices"), std::string::npos);
}

TEST(Mesh, MissingFileAndUnknownFormatAreClearErrors) {
  auto m = osteon::load_mesh("/nonexistent/dir/x.obj");
  ASSERT_FALSE(m);
  EXPECT_EQ(m.error().kind, osteon::ErrorKind::io);
  EXPECT_NE(m.error().message.find("/nonexistent/dir/x.obj"), std::string::npos);
  auto u = osteon::load_mesh("x.fbx");
  ASSERT_FALSE(u);
  EXPECT_NE(u.error().message.find("unsupported"), std::string::npos);
}

TEST(MeshPly, AsciiKeepsOrderAndUnreferencedVertices) {
  TempDir dir;
  const auto p = dir.write("a.ply",
                           "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
                           "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                           "0 0 0\n9 9 9\n1 0 0\n1 0 0\n0 1 0\n3 4 0 3\n");
  auto m = osteon::load_mesh(p);
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_EQ(m->vertices.size(), 5u);
  EXPECT_EQ(m->vertices[1], glm::dvec3(9, 9, 9));
  EXPECT_EQ(m->vertices[3], glm::dvec3(1, 0, 0));
  ASSERT_EQ(m->triangles.size(), 1u);
  EXPECT_EQ(m->triangles[0], (std::array<std::uint32_t, 3>{4, 0, 3}));
}

TEST(MeshPly, BinaryRoundTripsThroughSaveMesh) {
  TempDir dir;
  osteon::Mesh src;
  src.vertices = {{0.5, 0.25, 0.125}, {1, 2, 3}, {-1, -2, -3}, {1, 2, 3}};
  src.triangles = {{0, 1, 2}, {3, 2, 0}};
  ASSERT_TRUE(osteon::save_mesh(src, dir.path() / "b.ply"));
  auto m = osteon::load_mesh(dir.path() / "b.ply");
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_EQ(m->vertices.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(m->vertices[i], src.vertices[i]);  // exact in float
  EXPECT_EQ(m->triangles, src.triangles);
}

TEST(MeshPly, TruncatedBinaryIsAnError) {
  TempDir dir;
  osteon::Mesh src;
  src.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  src.triangles = {{0, 1, 2}};
  ASSERT_TRUE(osteon::save_mesh(src, dir.path() / "t.ply"));
  std::filesystem::resize_file(dir.path() / "t.ply", std::filesystem::file_size(dir.path() / "t.ply") - 20);
  auto m = osteon::load_mesh(dir.path() / "t.ply");
  // assimp either refuses the file or returns fewer vertices; never a crash, never garbage.
  if (m) {
    EXPECT_LE(m->vertices.size(), 3u);
  } else {
    EXPECT_NE(m.error().message.find("t.ply"), std::string::npos);
  }
}

TEST(MeshStl, BinaryFacetCornersAreVertices3fTo3fPlus2) {
  TempDir dir;
  osteon::Mesh src;
  src.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  src.triangles = {{0, 1, 2}, {0, 3, 1}};
  ASSERT_TRUE(osteon::save_mesh(src, dir.path() / "b.stl"));
  auto m = osteon::load_mesh(dir.path() / "b.stl");
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_EQ(m->vertices.size(), 6u);
  EXPECT_EQ(m->vertices[3], glm::dvec3(0, 0, 0));
  EXPECT_EQ(m->vertices[4], glm::dvec3(0, 0, 1));
  EXPECT_EQ(m->vertices[5], glm::dvec3(1, 0, 0));
}

TEST(MeshStl, AsciiFacetCornersAreVertices3fTo3fPlus2) {
  TempDir dir;
  const auto p = dir.write("a.stl",
                           "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                           "endloop\nendfacet\nfacet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\n"
                           "vertex 1 0 0\nendloop\nendfacet\nendsolid x\n");
  auto m = osteon::load_mesh(p);
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_EQ(m->vertices.size(), 6u);
  EXPECT_EQ(m->vertices[2], glm::dvec3(0, 1, 0));
  EXPECT_EQ(m->vertices[4], glm::dvec3(0, 0, 1));
  EXPECT_EQ(m->triangles[1], (std::array<std::uint32_t, 3>{3, 4, 5}));
}

TEST(MeshStl, GarbageIsAnErrorNotACrash) {
  TempDir dir;
  auto m = osteon::load_mesh(dir.write("g.stl", std::string("\x01\x02garbage", 9)));
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("g.stl"), std::string::npos);
}

}  // namespace
