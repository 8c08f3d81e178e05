// The osteon executable: `osteon frames` output contract, exit codes and messages.
#include "../anatomy/test_util.hpp"

#include <nlohmann/json.hpp>
#include <osteon/rt_core/calibration.hpp>

#include <array>
#include <cstdio>
#include <sys/wait.h>

namespace {
using osteon::test::TempDir;

struct Outcome {
  int status = -1;
  std::string out;
  std::string err;
};

// In a cross build the osteon executable is a target binary: it runs through the emulator
// (CMAKE_CROSSCOMPILING_EMULATOR, e.g. qemu-aarch64), empty natively.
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

TEST(Cli, FramesBuiltinWritesTheJsonContract) {
  TempDir dir;
  const Outcome r = run("frames --builtin", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["bones"].size(), 13u);
  const auto& hips = j["bones"][0];
  EXPECT_EQ(hips["name"], "hips");
  EXPECT_TRUE(hips["parent"].is_null());
  for (const char* k : {"centre", "x", "y", "z"}) EXPECT_EQ(hips[k].size(), 3u) << k;
  bool saw_fit = false;
  for (const auto& b : j["bones"]) {
    if (b["name"] == "thigh_l") {
      EXPECT_EQ(b["parent"], "hips");
      for (const char* k : {"radius", "rms", "max_residual", "cap_half_angle_deg"}) EXPECT_TRUE(b["fit"].contains(k)) << k;
      saw_fit = true;
    }
  }
  EXPECT_TRUE(saw_fit);
  EXPECT_NE(r.err.find("hips"), std::string::npos);  // the readable summary on stderr
}

TEST(Cli, NumbersRoundTripADouble) {
  TempDir dir;
  const Outcome r = run("frames --builtin -q", dir);
  ASSERT_EQ(r.status, 0);
  // Same numbers as the library computes, bit for bit.
  auto frames = osteon::compute_frames(osteon::generate_skeleton().anatomy, osteon::builtin_recipe());
  ASSERT_TRUE(frames);
  const auto j = nlohmann::json::parse(r.out);
  for (std::size_t i = 0; i < frames->size(); ++i) {
    EXPECT_EQ(j["bones"][i]["centre"][0].template get<double>(), (*frames)[i].frame.centre.x);
    EXPECT_EQ(j["bones"][i]["z"][2].template get<double>(), (*frames)[i].frame.z.z);
  }
}

TEST(Cli, FramesFromFilesWithRecipeRobustAndOutputFile) {
  TempDir dir;
  ASSERT_EQ(run("generate -o " + (dir.path() / "m").string() + " --vertices 5000 --format ply", dir).status, 0);
  const auto out = dir.path() / "frames.json";
  const Outcome r = run("frames " + (dir.path() / "m/anatomy.json").string() + " --recipe " + OSTEON_SOURCE_DIR +
                        "/examples/recipes/seed.json --robust -o " + out.string(),
                    dir);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream f(out);
  const auto j = nlohmann::json::parse(f);
  EXPECT_EQ(j["bones"].size(), 13u);
  EXPECT_TRUE(j["bones"][0].contains("robust"));
  EXPECT_TRUE(r.out.empty());
}

TEST(Cli, BadInputExitsTwoWithOneMessageNamingTheCulprit) {
  TempDir dir;
  dir.write("a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n");
  dir.write("m.json", R"({"format": "osteon-anatomy/1", "meshes": ["a.obj"], "vertex_count": 4, "regions": {"pelvis": [0, 1, 2]}})");
  const Outcome r = run("frames " + (dir.path() / "m.json").string(), dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("m.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("region '"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_TRUE(r.out.empty());

  dir.write("v.json", R"({"format": "osteon-anatomy/1", "meshes": ["a.obj"], "vertex_count": 5120, "regions": {}})");
  const Outcome v = run("frames " + (dir.path() / "v.json").string(), dir);
  EXPECT_EQ(v.status, 2);
  EXPECT_NE(v.err.find("vertex count"), std::string::npos) << v.err;

  const Outcome missing = run("frames " + (dir.path() / "none.json").string(), dir);
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.err.find("none.json"), std::string::npos);

  const Outcome recipe = run("frames --builtin --recipe " + dir.write("r.json", "{oops").string(), dir);
  EXPECT_EQ(recipe.status, 2);
  EXPECT_NE(recipe.err.find("r.json"), std::string::npos);
}

TEST(Cli, UsageErrorsExitTwo) {
  TempDir dir;
  EXPECT_EQ(run("frames", dir).status, 2);
  EXPECT_EQ(run("frames --builtin x.json", dir).status, 2);
  EXPECT_EQ(run("nonsense", dir).status, 2);
  EXPECT_EQ(run("--help", dir).status, 0);
}

}  // namespace

namespace {
using osteon::test::TempDir;

TEST(CliBridge, DemoRunsTheBuiltinMannequinForAFixedTime) {
  TempDir dir;
  const Outcome r = run("demo --seconds 0.3 -q", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("300 cycles"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mock mannequin"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("histogram"), std::string::npos) << r.err;
}

TEST(CliBridge, CheckAcceptsEveryExampleConfig) {
  TempDir dir;
  std::size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(OSTEON_SOURCE_DIR) / "examples")) {
    if (!e.path().string().ends_with("-mannequin.toml")) continue;
    const Outcome r = run("check " + e.path().string(), dir);
    EXPECT_EQ(r.status, 0) << e.path() << ": " << r.err;
    ++n;
  }
  EXPECT_GE(n, 4u);
}

TEST(CliBridge, CheckNamesFileLineAndKeyOfABadConfig) {
  TempDir dir;
  const auto p = dir.write("bad.toml", "format = \"osteon-mannequin/1\"\n[anatomy]\nbuiltin = true\n[loop]\nrate_hz = 0\n"
                                       "[[transports]]\nkind = \"mock\"\n");
  const Outcome r = run("check " + p.string(), dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bad.toml:5: key 'loop.rate_hz'"), std::string::npos) << r.err;
  const auto q = dir.write("bad2.toml", "format = \"osteon-mannequin/1\"\n[anatomy]\nbuiltin = true\n[[transports]]\nkind = \"telepathy\"\n");
  const Outcome r2 = run("check " + q.string(), dir);
  EXPECT_EQ(r2.status, 2);
  EXPECT_NE(r2.err.find("bad2.toml:5: key 'transports[0].kind'"), std::string::npos) << r2.err;
}

TEST(CliBridge, CalibrateZeroWritesTheCalibrationFileAtomically) {
  TempDir dir;
  std::ifstream in(std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/demo-mannequin.toml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  text.replace(text.find("[[transports]]"), 0, "[calibration]\nfile = \"cal.toml\"\n\n");
  const auto cfg = dir.write("mannequin.toml", text);
  const Outcome r = run("calibrate " + cfg.string() + " --zero --settle 0.1", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  auto cal = osteon::load_calibration(dir.path() / "cal.toml");
  ASSERT_TRUE(cal) << cal.error().message;
  EXPECT_EQ(cal->entries.size(), 30u);
  // The next run uses it.
  const Outcome again = run("run " + cfg.string() + " --seconds 0.1 -q", dir);
  EXPECT_EQ(again.status, 0) << again.err;
}

}  // namespace
