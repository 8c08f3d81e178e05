// `osteon register`: the command on synthetic patients (tests/registration/synthetic_patient.hpp),
// its manifest and report, `osteon frames` on the result, and its refusals (exit 2, one message
// naming the file or part, nothing written).
#include "../anatomy/test_util.hpp"
#include "synthetic_patient.hpp"

#include <nlohmann/json.hpp>
#include <osteon/anatomy/manifest.hpp>
#include <osteon/anatomy/mesh.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <string>
#include <sys/wait.h>
#include <vector>

namespace {
using osteon::test::TempDir;

struct Outcome {
  int status = -1;
  std::string out;
  std::string err;
};

std::string osteon_command() {
  const std::string emulator = OSTEON_EMULATOR;
  return emulator.empty() ? std::string(OSTEON_EXE) : emulator + " " + OSTEON_EXE;
}

Outcome run(const std::string& args, const TempDir& dir) {
  const auto err_file = dir.path() / "stderr.txt";
  const std::string cmd = osteon_command() + " " + args + " 2>" + err_file.string();
  Outcome r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream e(err_file);
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  return r;
}

nlohmann::json read_json(const std::filesystem::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

std::string template_manifest() { return std::string(OSTEON_SOURCE_DIR) + "/data/template/template.json"; }

// femur_r and tibia_r of a synthetic patient (mm, random pose), ~5000 vertices each.
const std::vector<osteon::testing::PatientPart>& knee_patient() {
  static const auto parts = [] {
    auto tmpl = osteon::load_anatomy(template_manifest());
    if (!tmpl) throw std::runtime_error(tmpl.error().message);
    osteon::testing::WarpOptions w;
    w.min_vertices = 5000;
    return osteon::testing::make_patient(*tmpl, {"femur_r", "tibia_r"}, w);
  }();
  return parts;
}

osteon::Mesh concatenate(const std::vector<osteon::testing::PatientPart>& parts) {
  osteon::Mesh m;
  for (const auto& p : parts) {
    const auto base = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), p.mesh.vertices.begin(), p.mesh.vertices.end());
    for (auto t : p.mesh.triangles) m.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  return m;
}

std::vector<std::string> bone_names(const nlohmann::json& frames) {
  std::vector<std::string> names;
  for (const auto& b : frames["bones"]) names.push_back(b["name"].get<std::string>());
  return names;
}

std::vector<std::string> skipped_names(const nlohmann::json& frames) {
  std::vector<std::string> names;
  if (frames.contains("skipped"))
    for (const auto& b : frames["skipped"]) names.push_back(b["bone"].get<std::string>());
  return names;
}

bool has(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

bool one_line(const Outcome& o) { return std::count(o.err.begin(), o.err.end(), '\n') == 1; }

TEST(CliRegister, KneeFromTwoFilesWritesAManifestInMmAndAReport) {
  TempDir dir;
  const auto& parts = knee_patient();
  ASSERT_TRUE(osteon::save_mesh(parts[0].mesh, dir.path() / "femur_r.ply"));
  ASSERT_TRUE(osteon::testing::save_stl_binary(parts[1].mesh, dir.path() / "tibia_r.stl"));
  std::filesystem::create_directories(dir.path() / "out");
  const auto out = dir.path() / "out/patient.json";
  const auto report = dir.path() / "out/report.json";
  const Outcome r = run("register " + (dir.path() / "femur_r.ply").string() + " " + (dir.path() / "tibia_r.stl").string() +
                            " -o " + out.string() + " --report " + report.string(),
                        dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(r.err.find("femur_r"), std::string::npos) << r.err;  // the summary on stderr

  auto anatomy = osteon::load_anatomy(out);
  ASSERT_TRUE(anatomy) << anatomy.error().message;
  // as the files hold them (the STL: three vertices per triangle)
  EXPECT_EQ(anatomy->mesh.vertices.size(), parts[0].mesh.vertices.size() + 3 * parts[1].mesh.triangles.size());
  for (const char* region : {"femur_head_r", "femur_condyle_medial_r", "femur_condyle_lateral_r",
                             "tibia_intercondylar_r", "tibia_malleolus_r"}) {
    ASSERT_EQ(anatomy->regions.count(region), 1u) << region;
    EXPECT_FALSE(anatomy->regions.at(region).empty()) << region;
  }
  EXPECT_EQ(anatomy->regions.count("femur_head_l"), 0u);
  const auto manifest = read_json(out);
  EXPECT_EQ(manifest["units"], "mm");
  EXPECT_TRUE(manifest.contains("skin"));

  const auto rep = read_json(report);
  ASSERT_EQ(rep["parts"].size(), 2u) << rep.dump(1);
  for (const auto& p : rep["parts"]) {
    for (const char* k : {"scale", "rms", "p95", "iterations", "seconds", "regions", "verdict"})
      EXPECT_TRUE(p.contains(k)) << k << " in " << p.dump();
    EXPECT_EQ(p["verdict"], "ok") << p.dump();
    EXPECT_GT(p["iterations"].get<int>(), 0);
    EXPECT_FALSE(p["regions"].empty());
    // noise 0.2 mm, a femur ~450 mm long: the deformed template lies on the scan
    EXPECT_LT(p["rms"].get<double>(), 2.0) << p.dump();
    EXPECT_GT(p["p95"].get<double>(), 0.0) << p.dump();
  }

  const auto frames_file = dir.path() / "out/frames.json";
  const Outcome f = run("frames " + out.string() + " -q -o " + frames_file.string(), dir);
  ASSERT_EQ(f.status, 0) << f.err;
  const auto frames = read_json(frames_file);
  const auto bones = bone_names(frames);
  EXPECT_TRUE(has(bones, "thigh_r")) << frames.dump();
  EXPECT_TRUE(has(bones, "shin_r")) << frames.dump();
  EXPECT_FALSE(has(bones, "hips"));
  const auto skipped = skipped_names(frames);
  EXPECT_TRUE(has(skipped, "hips")) << frames.dump();
  EXPECT_TRUE(has(skipped, "thigh_l")) << frames.dump();
  EXPECT_FALSE(has(skipped, "thigh_r"));
}

// The bones of `osteon frames MANIFEST --bones BONES` (exit 0 expected).
nlohmann::json frames_of(const std::filesystem::path& manifest, const std::string& bones, const TempDir& dir) {
  const Outcome f = run("frames " + manifest.string() + " -q --bones " + bones, dir);
  EXPECT_EQ(f.status, 0) << f.err;
  if (f.status != 0) return {};
  return nlohmann::json::parse(f.out);
}

const nlohmann::json* find_bone(const nlohmann::json& frames, const std::string& name) {
  for (const auto& b : frames["bones"])
    if (b["name"] == name) return &b;
  return nullptr;
}

// One file holding femur_r and tibia_r, `scan.ply=femur_r,tibia_r`: registered as one group.
// Returns the manifest written (empty on failure).
std::filesystem::path register_one_mesh(const TempDir& dir) {
  const auto& parts = knee_patient();
  EXPECT_TRUE(osteon::save_mesh(concatenate(parts), dir.path() / "scan.ply"));
  std::filesystem::create_directories(dir.path() / "one");
  const auto out = dir.path() / "one/patient.json";
  const Outcome r = run("register -q --template generic " + (dir.path() / "scan.ply").string() + "=femur_r,tibia_r -o " +
                            out.string() + " --report " + (dir.path() / "one/report.json").string(),
                        dir);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;  // -q
  return r.status == 0 ? out : std::filesystem::path{};
}

TEST(CliRegister, OneMeshHoldingTwoPartsRegistersEachPartAndGivesTheSameThigh) {
#ifdef OSTEON_REGISTRATION_SMALL
  GTEST_SKIP() << "native builds only (OSTEON_REGISTRATION_SMALL)";
#endif
  TempDir dir;
  const auto one = register_one_mesh(dir);
  ASSERT_FALSE(one.empty());
  const auto rep = read_json(dir.path() / "one/report.json");
  // The two parts are separate pieces of the file: each registered on its own, one report entry each.
  ASSERT_EQ(rep["parts"].size(), 2u) << rep.dump(1);
  EXPECT_EQ(rep["parts"][0]["parts"], nlohmann::json({"femur_r"})) << rep.dump(1);
  EXPECT_EQ(rep["parts"][1]["parts"], nlohmann::json({"tibia_r"})) << rep.dump(1);
  EXPECT_EQ(rep["parts"][0]["units"], "mm");
  EXPECT_EQ(rep["parts"][0]["mesh"], rep["parts"][1]["mesh"]);
  auto anatomy = osteon::load_anatomy(one);
  ASSERT_TRUE(anatomy) << anatomy.error().message;
  for (const char* region : {"femur_head_r", "femur_condyle_medial_r", "femur_condyle_lateral_r"})
    EXPECT_EQ(anatomy->regions.count(region), 1u) << region;

  // The same thigh as from two files (femur_r.ply, tibia_r.ply): each part is registered as a
  // file of its own would be, so to 0.1 mm and 0.1 degree.
  const auto& parts = knee_patient();
  ASSERT_TRUE(osteon::save_mesh(parts[0].mesh, dir.path() / "femur_r.ply"));
  ASSERT_TRUE(osteon::save_mesh(parts[1].mesh, dir.path() / "tibia_r.ply"));
  const auto two = dir.path() / "two.json";
  const Outcome r = run("register -q " + (dir.path() / "femur_r.ply").string() + " " + (dir.path() / "tibia_r.ply").string() +
                            " -o " + two.string(),
                        dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto a = frames_of(one, "thigh_r", dir);
  const auto b = frames_of(two, "thigh_r", dir);
  const auto* ta = find_bone(a, "thigh_r");
  const auto* tb = find_bone(b, "thigh_r");
  ASSERT_TRUE(ta != nullptr && tb != nullptr) << a.dump() << b.dump();
  const auto vec = [](const nlohmann::json& j) { return glm::dvec3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); };
  EXPECT_LT(glm::length(vec((*ta)["centre"]) - vec((*tb)["centre"])), 0.1) << ta->dump() << tb->dump();
  for (const char* axis : {"x", "y", "z"})
    EXPECT_LT(osteon::test::angle_deg(vec((*ta)[axis]), vec((*tb)[axis])), 0.1) << axis;
  EXPECT_TRUE(has(skipped_names(a), "hips")) << a.dump();
}

// The one-file form keeps the tibia's regions too (it left them out before the file was split
// into its pieces: tibia_intercondylar_r and tibia_malleolus_r under min_region_coverage).
TEST(CliRegister, OneMeshHoldingTwoPartsGivesTheShinToo) {
#ifdef OSTEON_REGISTRATION_SMALL
  GTEST_SKIP() << "native builds only (OSTEON_REGISTRATION_SMALL)";
#endif
  TempDir dir;
  const auto one = register_one_mesh(dir);
  ASSERT_FALSE(one.empty());
  const auto rep = read_json(dir.path() / "one/report.json");
  for (const auto& p : rep["parts"]) EXPECT_EQ(p["verdict"], "ok") << rep.dump(1);
  const auto f = frames_of(one, "thigh_r,shin_r", dir);
  EXPECT_NE(find_bone(f, "shin_r"), nullptr) << f.dump();
}

TEST(CliRegister, RefusalsExitTwoNamingTheFileAndWriteNothing) {
  TempDir dir;
  const auto out = dir.path() / "patient.json";
  const auto report = dir.path() / "report.json";
  const auto tail = " -o " + out.string() + " --report " + report.string();

  // A mesh with no vertices.
  const auto empty = dir.write("femur_r.obj", "# nothing\n");
  const Outcome e = run("register " + empty.string() + tail, dir);
  EXPECT_EQ(e.status, 2) << e.err;
  EXPECT_NE(e.err.find("femur_r.obj"), std::string::npos) << e.err;
  EXPECT_TRUE(one_line(e)) << e.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(report));

  // A part the template lacks.
  ASSERT_TRUE(osteon::save_mesh(knee_patient()[0].mesh, dir.path() / "x.ply"));
  const Outcome h = run("register " + (dir.path() / "x.ply").string() + "=hand_r" + tail, dir);
  EXPECT_EQ(h.status, 2) << h.err;
  EXPECT_NE(h.err.find("hand_r"), std::string::npos) << h.err;
  EXPECT_TRUE(one_line(h)) << h.err;
  EXPECT_FALSE(std::filesystem::exists(out));

  // A manifest that cannot be written (-o names a folder): neither it nor the report is left.
  std::filesystem::create_directories(dir.path() / "taken.json");
  const Outcome w = run("register " + (dir.path() / "x.ply").string() + "=femur_r -o " +
                            (dir.path() / "taken.json").string() + " --report " + report.string(),
                        dir);
  EXPECT_EQ(w.status, 2) << w.err;
  EXPECT_NE(w.err.find("taken.json"), std::string::npos) << w.err;
  EXPECT_FALSE(std::filesystem::exists(report));
  EXPECT_FALSE(std::filesystem::exists(report.string() + ".tmp"));

  // A template that is not there.
  const auto none = dir.path() / "no-such-template.json";
  const Outcome t = run("register --template " + none.string() + " " + (dir.path() / "x.ply").string() + "=femur_r" + tail, dir);
  EXPECT_EQ(t.status, 2) << t.err;
  EXPECT_NE(t.err.find("no-such-template.json"), std::string::npos) << t.err;
  EXPECT_TRUE(one_line(t)) << t.err;
  EXPECT_FALSE(std::filesystem::exists(out));

  // A patient file that is not there.
  const Outcome m = run("register " + (dir.path() / "tibia_r.ply").string() + tail, dir);
  EXPECT_EQ(m.status, 2) << m.err;
  EXPECT_NE(m.err.find("tibia_r.ply"), std::string::npos) << m.err;
  EXPECT_FALSE(std::filesystem::exists(out));

  // Usage: no -o.
  EXPECT_EQ(run("register " + (dir.path() / "x.ply").string() + "=femur_r", dir).status, 2);
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
