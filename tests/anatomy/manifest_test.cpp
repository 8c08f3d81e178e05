#include "test_util.hpp"

namespace {
using osteon::test::TempDir;

struct Fixture {
  TempDir dir;
  Fixture() {
    dir.write("a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    dir.write("b.obj", "v 5 5 5\nv 6 6 6\n");
  }
};

TEST(Manifest, ConcatenatesMeshesInListOrderAndDeduplicatesRegions) {
  Fixture fx;
  const auto p = fx.dir.write("m.json",
                              R"({"format": "osteon-anatomy/1", "meshes": ["a.obj", "b.obj"], "vertex_count": 5,
                                  "regions": {"r": [4, 3, 4, 0]}, "future_field": {"x": 1}})");
  auto a = osteon::load_anatomy(p);
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_EQ(a->mesh.vertices.size(), 5u);
  EXPECT_EQ(a->mesh.vertices[3], glm::dvec3(5, 5, 5));
  EXPECT_EQ(a->mesh_first_vertex, (std::vector<std::uint32_t>{0, 3}));
  EXPECT_EQ(a->regions.at("r"), (std::vector<std::uint32_t>{0, 3, 4}));
}

TEST(Manifest, VertexCountMismatchSaysVertexCount) {
  Fixture fx;
  auto a = osteon::load_anatomy(fx.dir.write(
      "m.json", R"({"format": "osteon-anatomy/1", "meshes": ["a.obj"], "vertex_count": 5120, "regions": {}})"));
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("vertex count"), std::string::npos) << a.error().message;
  EXPECT_NE(a.error().message.find("m.json"), std::string::npos);
}

TEST(Manifest, IndexOutOfRangeNamesTheRegion) {
  Fixture fx;
  auto a = osteon::load_anatomy(fx.dir.write(
      "m.json", R"({"format": "osteon-anatomy/1", "meshes": ["a.obj"], "regions": {"ilium_l": [0, 3]}})"));
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("region 'ilium_l'"), std::string::npos) << a.error().message;
  EXPECT_NE(a.error().message.find("out of range"), std::string::npos);
}

TEST(Manifest, NegativeOrFractionalIndexNamesTheRegion) {
  Fixture fx;
  for (const char* bad : {"-1", "1.5", "\"2\""}) {
    auto a = osteon::load_anatomy(fx.dir.write(
        "m.json", std::string(R"({"format": "osteon-anatomy/1", "meshes": ["a.obj"], "regions": {"pelvis": [0, )") +
                      bad + "]}}"));
    ASSERT_FALSE(a) << bad;
    EXPECT_NE(a.error().message.find("region 'pelvis'"), std::string::npos) << a.error().message;
  }
}

TEST(Manifest, MalformedJsonNamesTheFileAndPosition) {
  Fixture fx;
  auto a = osteon::load_anatomy(fx.dir.write("m.json", "{\"format\": \"osteon-anatomy/1\",\n \"meshes\": [\"a.obj\"\n"));
  ASSERT_FALSE(a);
  EXPECT_EQ(a.error().kind, osteon::ErrorKind::parse);
  EXPECT_NE(a.error().message.find("m.json"), std::string::npos);
  EXPECT_NE(a.error().message.find("line"), std::string::npos) << a.error().message;
}

TEST(Manifest, WrongFormatMissingMeshesAndMissingFileAreRefused) {
  Fixture fx;
  auto f = osteon::load_anatomy(fx.dir.write("f.json", R"({"format": "osteon-anatomy/2", "meshes": ["a.obj"], "regions": {}})"));
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("format"), std::string::npos);
  auto m = osteon::load_anatomy(fx.dir.write("m.json", R"({"format": "osteon-anatomy/1", "regions": {}})"));
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("meshes"), std::string::npos);
  auto g = osteon::load_anatomy(fx.dir.write("g.json", R"({"format": "osteon-anatomy/1", "meshes": ["gone.obj"], "regions": {}})"));
  ASSERT_FALSE(g);
  EXPECT_NE(g.error().message.find("gone.obj"), std::string::npos);
  auto n = osteon::load_anatomy(fx.dir.path() / "nothing.json");
  ASSERT_FALSE(n);
  EXPECT_EQ(n.error().kind, osteon::ErrorKind::io);
}

TEST(Manifest, NanInAListedMeshIsRefusedWithTheMeshFile) {
  Fixture fx;
  fx.dir.write("nan.obj", "v 0 0 0\nv inf 0 0\n");
  auto a = osteon::load_anatomy(fx.dir.write("m.json", R"({"format": "osteon-anatomy/1", "meshes": ["nan.obj"], "regions": {}})"));
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("nan.obj"), std::string::npos);
}

}  // namespace

namespace {
TEST(Manifest, UnitsDefaultToMetresAndMillimetresRoundTrip) {
  Fixture fx;
  auto none = osteon::load_anatomy(fx.dir.write("n.json", R"({"format": "osteon-anatomy/1", "meshes": ["a.obj"], "regions": {}})"));
  ASSERT_TRUE(none) << none.error().message;
  EXPECT_EQ(none->units, osteon::LengthUnit::metre);
  EXPECT_EQ(none->metres_per_unit(), 1.0);
  auto m = osteon::load_anatomy(fx.dir.write("m.json", R"({"format": "osteon-anatomy/1", "units": "m", "meshes": ["a.obj"], "regions": {}})"));
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->units, osteon::LengthUnit::metre);
  auto mm = osteon::load_anatomy(fx.dir.write("mm.json", R"({"format": "osteon-anatomy/1", "units": "mm", "meshes": ["a.obj"], "regions": {}})"));
  ASSERT_TRUE(mm) << mm.error().message;
  EXPECT_EQ(mm->units, osteon::LengthUnit::millimetre);
  EXPECT_EQ(mm->metres_per_unit(), 1e-3);

  // save_manifest writes "units" for millimetres (and nothing for metres: as before).
  ASSERT_TRUE(osteon::save_manifest(*mm, {"a.obj"}, fx.dir.path() / "saved-mm.json"));
  auto back = osteon::load_anatomy(fx.dir.path() / "saved-mm.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->units, osteon::LengthUnit::millimetre);
  ASSERT_TRUE(osteon::save_manifest(*none, {"a.obj"}, fx.dir.path() / "saved-m.json"));
  std::ifstream in(fx.dir.path() / "saved-m.json");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(text.find("units"), std::string::npos) << text;
}

TEST(Manifest, BadUnitsAreRefusedNamingTheKey) {
  Fixture fx;
  for (const char* units : {R"("cm")", R"("M")", R"("")", "1000", "null", R"(["mm"])"}) {
    const auto p = fx.dir.write("u.json", std::string(R"({"format": "osteon-anatomy/1", "units": )") + units +
                                              R"(, "meshes": ["a.obj"], "regions": {}})");
    auto a = osteon::load_anatomy(p);
    ASSERT_FALSE(a) << units;
    EXPECT_EQ(a.error().kind, osteon::ErrorKind::invalid) << units;
    EXPECT_NE(a.error().message.find("u.json"), std::string::npos) << a.error().message;
    EXPECT_NE(a.error().message.find("key 'units'"), std::string::npos) << a.error().message;
    EXPECT_NE(a.error().message.find(units), std::string::npos) << a.error().message;
  }
}
}  // namespace
