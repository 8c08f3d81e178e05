// The osteon executable: `osteon frames` output contract, exit codes and messages.
#include <osteon/rt_core/clock.hpp>
#include "../anatomy/test_util.hpp"

#include <nlohmann/json.hpp>
#include <osteon/rt_core/calibration.hpp>
#include <osteon/rt_core/step.hpp>

#include <array>
#include <cstdio>
#include <sys/wait.h>
#include <csignal>
#include <ctime>
#include <unistd.h>
#include <algorithm>
#include <cstring>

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

TEST(Cli, FramesBuiltinRunsTheWithHeadExampleRecipe) {
  // The built-in model carries every region the example recipes use (the head's, the feet's).
  TempDir dir;
  const Outcome r = run("frames --builtin -q --recipe " + std::string(OSTEON_SOURCE_DIR) + "/examples/recipes/with-head.json", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["bones"].size(), 16u);
  std::vector<std::string> names;
  for (const auto& b : j["bones"]) names.push_back(b["name"].get<std::string>());
  for (const char* n : {"head", "foot_l", "foot_r"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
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

// One read of the whole file (not byte by byte: under ThreadSanitizer on a loaded machine a
// byte-wise read of the SIGHUP test's tens of MB of pose lines took minutes per call).
std::string read_file(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary | std::ios::ate);
  if (!f) return {};
  std::string s(static_cast<std::size_t>(f.tellg()), '\0');
  f.seekg(0);
  f.read(s.data(), static_cast<std::streamsize>(s.size()));
  s.resize(static_cast<std::size_t>(f.gcount()));
  return s;
}

TEST(Cli, ExportWritesAGlbWithAndWithoutPoses) {
  TempDir dir;
  const auto still = dir.path() / "a.glb";
  const Outcome r = run("export --builtin -o " + still.string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(read_file(still).substr(0, 4), "glTF");
  EXPECT_TRUE(r.out.empty());
  const auto animated = dir.path() / "b.glb";
  const std::string poses = std::string(OSTEON_SOURCE_DIR) + "/tests/viz/data/builtin-poses.jsonl";
  const Outcome p = run("export --builtin --poses " + poses + " -o " + animated.string(), dir);
  ASSERT_EQ(p.status, 0) << p.err;
  EXPECT_NE(p.err.find("11 animation keyframes"), std::string::npos) << p.err;
  EXPECT_GT(std::filesystem::file_size(animated), std::filesystem::file_size(still));

  // From files, with the manifest's skin ranges and a recipe.
  ASSERT_EQ(run("generate -o " + (dir.path() / "m").string() + " --vertices 3000", dir).status, 0);
  const auto manifest = dir.path() / "m/anatomy.json";
  auto j = nlohmann::json::parse(read_file(manifest));
  j["skin"] = {{"chest", {{0, 3}}}};
  dir.write("m/anatomy.json", j.dump());
  const Outcome f = run("export " + manifest.string() + " --recipe " + OSTEON_SOURCE_DIR +
                        "/examples/recipes/seed.json -o " + (dir.path() / "c.glb").string(), dir);
  EXPECT_EQ(f.status, 0) << f.err;
}

TEST(Cli, ExportAndFigureBadInputExitTwoWithOneMessage) {
  TempDir dir;
  const auto one_line = [](const Outcome& o) { return std::count(o.err.begin(), o.err.end(), '\n') == 1; };
  const auto poses = dir.write("p.jsonl", "{\"t\": 0, \"bones\": []}\n{oops\n");
  const Outcome bad = run("export --builtin --poses " + poses.string() + " -o " + (dir.path() / "x.glb").string(), dir);
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("p.jsonl:2"), std::string::npos) << bad.err;
  EXPECT_TRUE(one_line(bad)) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "x.glb"));

  const auto partial = dir.write("q.jsonl", R"({"t": 0, "bones": [{"name": "hips", "position": [0, 1, 0], "rotation": [1, 0, 0, 0]}]})");
  const Outcome missing = run("export --builtin --poses " + partial.string() + " -o " + (dir.path() / "x.glb").string(), dir);
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.err.find("q.jsonl: seq 0: bone 'lower_spine' missing"), std::string::npos) << missing.err;
  EXPECT_TRUE(one_line(missing)) << missing.err;

  const Outcome unwritable = run("export --builtin -o " + (dir.path() / "no/such/dir/x.glb").string(), dir);
  EXPECT_EQ(unwritable.status, 2);
  EXPECT_NE(unwritable.err.find("x.glb"), std::string::npos) << unwritable.err;

  const Outcome none = run("export " + (dir.path() / "none.json").string() + " -o x.glb", dir);
  EXPECT_EQ(none.status, 2);
  EXPECT_NE(none.err.find("none.json"), std::string::npos);
  EXPECT_TRUE(one_line(none)) << none.err;

  EXPECT_EQ(run("export --builtin", dir).status, 2);              // -o is required
  EXPECT_EQ(run("export --builtin a.json -o x.glb", dir).status, 2);  // one input only
  EXPECT_EQ(run("figure -o x.svg", dir).status, 2);
  EXPECT_EQ(run("figure --builtin", dir).status, 2);
}

TEST(Cli, FigureWritesTheSvg) {
  TempDir dir;
  const auto out = dir.path() / "frames.svg";
  const Outcome r = run("figure --builtin -o " + out.string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string svg = read_file(out);
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("class=\"axis-x\" data-bone=\"hips\""), std::string::npos);
  const Outcome s = run("figure --builtin -q -o -", dir);
  ASSERT_EQ(s.status, 0);
  EXPECT_EQ(s.out, svg);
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

namespace {

TEST(CliBridge, DemoWritesOnePoseLinePerCycle) {
  osteon::test::TempDir dir;
  const auto poses = dir.path() / "poses.jsonl";
  const Outcome r = run("demo --seconds 0.2 -q --poses " + poses.string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream in(poses);
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["seq"].get<std::size_t>(), n);
    EXPECT_EQ(j["bones"].size(), 13u);
    EXPECT_EQ(j["bones"][0]["rotation"].size(), 4u);
    ++n;
  }
  EXPECT_EQ(n, 200u);
}

}  // namespace

// ---- record and replay through the executable ----
namespace {

std::string slurp(const std::filesystem::path& p) { return read_file(p); }
std::size_t count_lines(const std::filesystem::path& p) {
  const std::string s = slurp(p);
  std::size_t n = 0;  // memchr: one range check under ThreadSanitizer, not one per byte
  for (const char* c = s.data(); (c = static_cast<const char*>(std::memchr(c, '\n', static_cast<std::size_t>(s.data() + s.size() - c)))) != nullptr; ++c) ++n;
  return n;
}
std::string demo_config() { return (std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/demo-mannequin.toml").string(); }

TEST(CliRecord, DemoRecordThenReplayGivesBitIdenticalPoseLines) {
  osteon::test::TempDir dir;
  const auto rec = dir.path() / "rec";
  const Outcome live = run("demo --seconds 0.5 -q --record " + rec.string() + " --poses " + (dir.path() / "live.jsonl").string(), dir);
  ASSERT_EQ(live.status, 0) << live.err;
  EXPECT_NE(live.err.find("recording " + rec.string() + ": 500 cycles"), std::string::npos) << live.err;
  EXPECT_EQ(count_lines(rec / "cycles.log"), 500u);
  for (const char* mode : {"--as-fast-as-possible", "--speed 8"}) {
    const auto out = dir.path() / "replay.jsonl";
    const Outcome r = run("replay " + rec.string() + " " + demo_config() + " " + mode + " --poses " + out.string(), dir);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("replayed 500 cycles"), std::string::npos) << r.err;
    const std::string a = slurp(dir.path() / "live.jsonl"), b = slurp(out);
    EXPECT_EQ(count_lines(out), 500u);
    if (live.err.find(" 0 lost") == std::string::npos) {
      // The recorder's writer fell behind (a loaded machine, a sanitizer): the cycles that lost
      // items replay without them, and the replay must say so rather than differ silently.
      EXPECT_NE(r.err.find("cycles incomplete"), std::string::npos) << live.err << r.err;
      continue;
    }
    EXPECT_TRUE(a == b) << mode << ": the replay's pose lines differ from the live run's\n" << live.err << r.err;
  }
}

TEST(CliRecord, PythonCanReadsTheCanLog) {
  osteon::test::TempDir dir;
  const auto rec = dir.path() / "rec";
  const Outcome live = run("demo --seconds 0.3 -q --record " + rec.string(), dir);
  ASSERT_EQ(live.status, 0) << live.err;
  // python-can (python3-can), an independent reader of the candump -L format; Debian's
  // interpreter by path (a pyenv or venv python3 earlier in PATH would not see python3-can).
  const auto script = dir.write("read.py", R"(import sys, can
n = 0; last = 0.0; ids = set()
for m in can.CanutilsLogReader(sys.argv[1]):
    assert m.channel == "mock0", m.channel
    assert not m.is_extended_id and not m.is_fd and m.dlc == 8, m
    assert m.timestamp >= last, (m.timestamp, last)
    last = m.timestamp; ids.add(m.arbitration_id); n += 1
print(n, " ".join("%X" % i for i in sorted(ids)))
)");
  const std::string cmd = "/usr/bin/python3 " + script.string() + " " + (rec / "can.log").string() + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  std::array<char, 4096> buf{};
  std::size_t k = 0;
  while ((k = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), k);
  ASSERT_EQ(pclose(p), 0) << out << "(python3-can missing? bash .ci/install-deps installs it)";
  // Every frame of every cycle: the cycles log says how many.
  std::size_t frames = 0;
  std::ifstream cyc(rec / "cycles.log");
  std::int64_t wake = 0, c = 0, lost = 0, merged = 0;
  while (cyc >> wake >> c >> lost >> merged) frames += static_cast<std::size_t>(c);  // (format 2: LOST MERGED)
  EXPECT_GT(frames, 0u);
  EXPECT_EQ(out, std::to_string(frames) + " 100 101 102 103 104 105 106 107\n");
}

using osteon::monotonic_ns;

TEST(CliRecord, SigkillLosesAtMostTheLastSecond) {
  osteon::test::TempDir dir;
  const auto rec = dir.path() / "rec";
  const std::string cmd = "exec " + osteon_command() + " demo --seconds 120 -q --record " + rec.string() + " 2>/dev/null";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until a good second of cycles is on disk (whatever the machine's speed), then kill.
  for (int i = 0; i < 600 && count_lines(rec / "cycles.log") < 1500; ++i) usleep(50'000);
  ASSERT_GE(count_lines(rec / "cycles.log"), 1500u) << "the recording did not grow";
  const std::int64_t kill_ns = monotonic_ns();
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFSIGNALED(st));
  // Everything but possibly one cut line parses, and the log reaches to within 1 s of the kill.
  std::ifstream cyc(rec / "cycles.log");
  std::string line, last_complete;
  while (std::getline(cyc, line))
    if (!cyc.eof()) last_complete = line;
  ASSERT_FALSE(last_complete.empty());
  const std::int64_t last_wake = std::stoll(last_complete.substr(0, last_complete.find(' ')));
  EXPECT_GE(last_wake, kill_ns - 1'000'000'000) << "more than the last second was lost";
  EXPECT_LE(last_wake, kill_ns);
  // And the cut recording replays up to its last complete cycle.
  const Outcome r = run("replay " + rec.string() + " " + demo_config() + " --as-fast-as-possible", dir);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("replayed "), std::string::npos) << r.err;
}

TEST(CliRecord, ReplayOfABadRecordingExitsTwoNamingFileAndLine) {
  osteon::test::TempDir dir;
  const auto rec = dir.path() / "rec";
  ASSERT_EQ(run("demo --seconds 0.05 -q --record " + rec.string(), dir).status, 0);
  std::string can = slurp(rec / "can.log");
  const auto second = can.find('\n') + 1;
  can.replace(can.find('#', second), 1, "?");
  std::ofstream(rec / "can.log", std::ios::binary) << can;
  const Outcome r = run("replay " + rec.string() + " " + demo_config() + " --as-fast-as-possible", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("can.log:2:"), std::string::npos) << r.err;
  // A config whose transports are not the recording's.
  const Outcome w = run("replay " + rec.string() + " " + (std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/hid-mannequin.toml").string(), dir);
  EXPECT_EQ(w.status, 2);
  EXPECT_NE(w.err.find("transports[0]"), std::string::npos) << w.err;
}

}  // namespace

// ---- osteon bench, and SIGHUP in osteon run ----
namespace {

TEST(CliBench, JsonAndSvgCarryBothLoops) {
  osteon::test::TempDir dir;
  const auto svg = dir.path() / "bench.svg";
  const Outcome r = run("bench --seconds 0.3 --json --svg " + svg.string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* loop : {"bare", "osteon"}) {
    EXPECT_EQ(j[loop]["samples"].get<int>(), 300) << loop;
    EXPECT_LE(j[loop]["p50_ns"].get<std::int64_t>(), j[loop]["p99_ns"].get<std::int64_t>());
    EXPECT_LE(j[loop]["p99_ns"].get<std::int64_t>(), j[loop]["p999_ns"].get<std::int64_t>());
    EXPECT_LE(j[loop]["p999_ns"].get<std::int64_t>(), j[loop]["max_ns"].get<std::int64_t>());
  }
  EXPECT_NEAR(j["p99_ratio"].get<double>(),
              j["osteon"]["p99_ns"].get<double>() / j["bare"]["p99_ns"].get<double>(), 1e-9);
  EXPECT_EQ(j["handoff"]["samples"].get<int>(), 300);  // the mock sends every cycle
  EXPECT_LE(j["handoff"]["median_ns"].get<std::int64_t>(), j["handoff"]["max_ns"].get<std::int64_t>());
  // The histogram: every cycle of each loop in exactly one bar.
  const std::string s = slurp(svg);
  ASSERT_TRUE(s.starts_with("<svg") && s.ends_with("</svg>\n"));
  for (const std::string cls : {"bar-bare", "bar-osteon"}) {
    std::size_t sum = 0, bars = 0;
    for (auto p = s.find("class=\"" + cls + "\""); p != std::string::npos; p = s.find("class=\"" + cls + "\"", p + 1)) {
      const auto c = s.find("data-count=\"", p) + 12;
      sum += std::stoul(s.substr(c, s.find('"', c) - c));
      ++bars;
    }
    EXPECT_EQ(sum, 300u) << cls;
    EXPECT_GE(bars, 1u);
  }
  EXPECT_EQ(std::count(s.begin(), s.end(), '<') , std::count(s.begin(), s.end(), '>'));
}

double knee_deg(const nlohmann::json& line) {
  std::array<double, 4> thigh{}, shin{};
  for (const auto& b : line["bones"]) {
    if (b["name"] == "thigh_l") thigh = b["rotation"].get<std::array<double, 4>>();
    if (b["name"] == "shin_l") shin = b["rotation"].get<std::array<double, 4>>();
  }
  const double w = thigh[0] * shin[0] + thigh[1] * shin[1] + thigh[2] * shin[2] + thigh[3] * shin[3];  // (conj(a) b).w
  return 2.0 * std::acos(std::min(1.0, std::abs(w))) * 180.0 / 3.14159265358979323846;
}

nlohmann::json last_pose(const std::filesystem::path& p) {
  const std::string s = slurp(p);
  auto end = s.rfind('\n');
  if (end == std::string::npos || end == 0) return {};
  const auto start = s.rfind('\n', end - 1);
  return nlohmann::json::parse(s.substr(start == std::string::npos ? 0 : start + 1, end - (start == std::string::npos ? 0 : start + 1)));
}

TEST(CliBridge, SighupReloadsTheCalibrationAndTheNewZeroIsApplied) {
  osteon::test::TempDir dir;
  // The mock holds the left knee at 30 degrees; everything else at 0.
  dir.write("pose.csv", "t,knee_l\n0,30\n100000,30\n");
  std::string text = slurp(demo_config());
  text.replace(text.find("protocol = \"reference\""), 0, "keyframes = \"pose.csv\"\n");
  text.replace(text.find("[[transports]]"), 0, "[calibration]\nfile = \"cal.toml\"\n\n");
  const auto cfg = dir.write("mannequin.toml", text);
  ASSERT_TRUE(osteon::save_calibration({{{"knee_l", 2048.0}}}, dir.path() / "cal.toml"));
  const auto poses = dir.path() / "poses.jsonl";
  const auto err = dir.path() / "run.err";
  const std::string cmd = "exec " + osteon_command() + " run " + cfg.string() + " --seconds 120 --poses " + poses.string() + " 2>" + err.string();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  auto wait_lines = [&](std::size_t n) {
    for (int i = 0; i < 1200 && count_lines(poses) < n; ++i) usleep(50'000);
    return count_lines(poses) >= n;
  };
  ASSERT_TRUE(wait_lines(300)) << slurp(err);
  EXPECT_NEAR(knee_deg(last_pose(poses)), 30.0, 0.1);  // 12-bit counts: 0.088 degree steps
  // New zero: 10 degrees further on, so the same knee now reads 20 degrees.
  ASSERT_TRUE(osteon::save_calibration({{{"knee_l", 2048.0 + 4096.0 * 10.0 / 360.0}}}, dir.path() / "cal.toml"));
  ASSERT_EQ(kill(pid, SIGHUP), 0);
  for (int i = 0; i < 600 && slurp(err).find("calibration reloaded") == std::string::npos; ++i) usleep(50'000);
  ASSERT_NE(slurp(err).find("calibration reloaded"), std::string::npos) << slurp(err);
  const std::size_t after = count_lines(poses);
  ASSERT_TRUE(wait_lines(after + 300)) << slurp(err);
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int st = 0;
  waitpid(pid, &st, 0);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(err);  // SIGTERM: a clean stop
  EXPECT_NEAR(knee_deg(last_pose(poses)), 20.0, 0.1);
  EXPECT_NE(slurp(err).find("cycles"), std::string::npos) << "no summary at exit: " << slurp(err);
}

}  // namespace

namespace {

// The float payload (BIN chunk) of a .glb.
std::vector<float> glb_floats(const std::filesystem::path& p, nlohmann::json& doc) {
  const std::string s = slurp(p);
  std::uint32_t json_len = 0, bin_len = 0;
  std::memcpy(&json_len, s.data() + 12, 4);
  doc = nlohmann::json::parse(s.substr(20, json_len));
  std::memcpy(&bin_len, s.data() + 20 + json_len, 4);
  std::vector<float> f(bin_len / 4);
  std::memcpy(f.data(), s.data() + 28 + json_len, f.size() * 4);
  return f;
}

TEST(CliRecord, ExportOfARecordingAnimatesTheReplayedPoses) {
  osteon::test::TempDir dir;
  const auto rec = dir.path() / "rec";
  const auto live = dir.path() / "live.jsonl";
  ASSERT_EQ(run("demo --seconds 0.3 -q --record " + rec.string() + " --poses " + live.string(), dir).status, 0);
  const auto a = dir.path() / "from-recording.glb", b = dir.path() / "from-poses.glb";
  const Outcome r = run("export --builtin --recording " + rec.string() + " --config " + demo_config() + " -o " + a.string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("300 animation keyframes"), std::string::npos) << r.err;
  ASSERT_EQ(run("export --builtin --poses " + live.string() + " -o " + b.string(), dir).status, 0);
  // The same skeleton and the same motion, keyed at the same times: the poses the live run
  // wrote (normalised when read back) and the ones the replay computed agree to float precision.
  nlohmann::json ja, jb;
  const auto fa = glb_floats(a, ja), fb = glb_floats(b, jb);
  ASSERT_EQ(fa.size(), fb.size());
  for (std::size_t i = 0; i < fa.size(); ++i) ASSERT_NEAR(fa[i], fb[i], 1e-6f) << "float " << i;
  ASSERT_EQ(ja["animations"].size(), 1u);
  EXPECT_EQ(ja["animations"][0]["channels"].size(), 26u);  // 13 bones x (rotation, translation)
  EXPECT_EQ(ja["accessors"].size(), jb["accessors"].size());
  // --recording needs --config; and excludes --poses.
  EXPECT_EQ(run("export --builtin --recording " + rec.string() + " -o " + a.string(), dir).status, 2);
  EXPECT_EQ(run("export --builtin --poses " + live.string() + " --recording " + rec.string() + " --config " + demo_config() + " -o " + a.string(), dir).status, 2);
}

}  // namespace

// ---- the config: every error at once, overrides, --print, outputs in the file ----
namespace {

std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(CliConfig, CheckReportsThreeErrorsInOneRun) {
  osteon::test::TempDir dir;
  const auto p = dir.write("three.toml",
                           "format = \"osteon-mannequin/1\"\nrig = \"builtin\"\n[anatomy]\nbuiltin = true\n"
                           "[loop]\nrate_hz = 0\n"                                  // 6
                           "[outputs.shm]\n"                                        // 7: no name
                           "[[transports]]\nkind = \"mock\"\n"
                           "[[channels]]\nname = \"knee_l\"\ngear_ratio = 0\n");  // 12
  const Outcome r = run("check " + p.string(), dir);
  EXPECT_EQ(r.status, 2);
  const std::string f = p.string();
  EXPECT_NE(r.err.find(f + ":6: key 'loop.rate_hz'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(f + ":7: key 'outputs.shm.name'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(f + ":12: channel 'knee_l': key 'gear_ratio'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("3 errors"), std::string::npos) << r.err;
}

TEST(CliConfig, CheckListsEachOverrideOfTheIncludedRig) {
  osteon::test::TempDir dir;
  const auto p = std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/gpio-mannequin.toml";
  const Outcome r = run("check " + p.string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* ch : {"knee_l", "knee_r", "elbow_l", "elbow_r"})
    EXPECT_NE(r.out.find(std::string("override: channel '") + ch + "' (" + p.string() + ":"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(": ok: 13 bones, 30 channels"), std::string::npos) << r.out;
}

TEST(CliConfig, CheckPrintWritesAConfigThatCheckAcceptsAndPrintsTheSame) {
  osteon::test::TempDir dir;
  for (const char* name : {"mixed", "cia406"}) {
    const auto p = std::filesystem::path(OSTEON_SOURCE_DIR) / "examples" / (std::string(name) + "-mannequin.toml");
    const Outcome r = run("check " + p.string() + " --print", dir);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.out.find("rig = "), std::string::npos);  // resolved: no include left
    EXPECT_NE(r.out.find("# override: channel 'elbow_l'"), std::string::npos) << r.out;
    const auto printed = dir.write(std::string(name) + ".toml", r.out);
    const Outcome again = run("check " + printed.string() + " --print", dir);
    ASSERT_EQ(again.status, 0) << again.err;
    auto body = [](const std::string& s) { return s.substr(s.find("\nformat = ")); };
    EXPECT_EQ(body(again.out), body(r.out));
  }
}

TEST(CliConfig, CheckPrintRoundTripsTheDdsOutputTableAndNamesItsBadKeys) {
  osteon::test::TempDir dir;
  std::string text = read_all(std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/demo-mannequin.toml");
  const auto good = dir.write("dds.toml", text + "\n[outputs.dds]\ndomain = 7\npartition = \"room-2\"\nmannequin_id = \"bed-3\"\n"
                                                 "world_frame = \"ward\"\nrate_hz = 250\n");
  const Outcome r = run("check " + good.string() + " --print", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto at = r.out.find("[outputs.dds]");
  ASSERT_NE(at, std::string::npos) << r.out;
  for (const char* kv : {"domain = 7", "partition = \"room-2\"", "mannequin_id = \"bed-3\"", "world_frame = \"ward\"",
                         "rate_hz = 250"})
    EXPECT_NE(r.out.find(kv, at), std::string::npos) << kv << " in " << r.out;
  const auto printed = dir.write("printed.toml", r.out);
  const Outcome again = run("check " + printed.string() + " --print", dir);
  ASSERT_EQ(again.status, 0) << again.err;
  auto body = [](const std::string& s) { return s.substr(s.find("\nformat = ")); };
  EXPECT_EQ(body(again.out), body(r.out));
  const auto lines = std::count(text.begin(), text.end(), '\n');
  const auto bad = dir.write("bad.toml", text + "\n[outputs.dds]\ndomain = 300\nmannequin_id = \"\"\ncolour = 1\n");
  const Outcome e = run("check " + bad.string(), dir);
  EXPECT_EQ(e.status, 2);
  const std::string f = bad.string();
  EXPECT_NE(e.err.find(f + ":" + std::to_string(lines + 3) + ": key 'outputs.dds.domain'"), std::string::npos) << e.err;
  EXPECT_NE(e.err.find(f + ":" + std::to_string(lines + 4) + ": key 'outputs.dds.mannequin_id'"), std::string::npos) << e.err;
  EXPECT_NE(e.err.find(f + ":" + std::to_string(lines + 5) + ": key 'outputs.dds.colour'"), std::string::npos) << e.err;
  const Outcome v = run("--version", dir);
  EXPECT_NE(v.out.find("DDS output: "), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("Fast path: " + std::string(osteon::fast_variant().name) + " (compiled:"), std::string::npos) << v.out;
}

TEST(CliConfig, RunPublishesTheOutputsOfItsConfigAndAFlagOverridesItsTable) {
  osteon::test::TempDir dir;
  std::string text = read_all(std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/demo-mannequin.toml");
  text += "\n[outputs.poses]\npath = \"from-config.jsonl\"\n";
  const auto cfg = dir.write("m.toml", text);
  const Outcome r = run("run " + cfg.string() + " --seconds 0.05 -q", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "from-config.jsonl")) << r.err;  // next to the config
  std::filesystem::remove(dir.path() / "from-config.jsonl");
  const auto flag = dir.path() / "from-flag.jsonl";
  const Outcome f = run("run " + cfg.string() + " --seconds 0.05 -q --poses " + flag.string(), dir);
  ASSERT_EQ(f.status, 0) << f.err;
  EXPECT_TRUE(std::filesystem::exists(flag));
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "from-config.jsonl"));
}

}  // namespace

// `osteon frames` on a partial anatomy: a knee only (the built-in model, the left knee's regions).
namespace {
std::filesystem::path write_knee(const TempDir& dir) {
  auto sk = osteon::generate_skeleton();
  sk.anatomy = osteon::test::knee_only(sk.anatomy);
  auto p = osteon::write_skeleton(sk, dir.path() / "knee");
  EXPECT_TRUE(p) << p.error().message;
  return p ? *p : std::filesystem::path();
}

TEST(Cli, FramesOnAKneeOnlyComputesTheShinAndListsTheSkippedBones) {
  TempDir dir;
  const auto knee = write_knee(dir);
  const Outcome r = run("frames " + knee.string(), dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["bones"].size(), 1u);
  EXPECT_EQ(j["bones"][0]["name"], "shin_l");
  EXPECT_EQ(j["bones"][0]["parent"], "thigh_l");  // the recipe's, though thigh_l was skipped
  nlohmann::json expected = nlohmann::json::array();
  for (const auto& s : osteon::test::knee_only_skipped()) expected.push_back({{"bone", s.bone}, {"missing", s.missing}});
  EXPECT_EQ(j["skipped"], expected) << j["skipped"].dump();
  EXPECT_NE(r.err.find("skipped thigh_l: missing region femur_head_l\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("skipped hips: missing regions pelvis, l4_body, ilium_l, ilium_r\n"), std::string::npos) << r.err;
  // -q drops the summary, not the skipped bones.
  const Outcome q = run("frames -q " + knee.string(), dir);
  ASSERT_EQ(q.status, 0) << q.err;
  EXPECT_EQ(q.out, r.out);
  EXPECT_EQ(std::count(q.err.begin(), q.err.end(), '\n'), 12) << q.err;
  EXPECT_NE(q.err.find("skipped thigh_l"), std::string::npos) << q.err;
  // --bones demands: shin_l is there, thigh_l lacks femur_head_l, tail is no bone.
  const Outcome shin = run("frames -q --bones shin_l " + knee.string(), dir);
  EXPECT_EQ(shin.status, 0) << shin.err;
  EXPECT_EQ(shin.out, r.out);
  const Outcome thigh = run("frames --bones shin_l,thigh_l " + knee.string(), dir);
  EXPECT_EQ(thigh.status, 2);
  EXPECT_TRUE(thigh.out.empty());
  EXPECT_NE(thigh.err.find("bone 'thigh_l'"), std::string::npos) << thigh.err;
  EXPECT_NE(thigh.err.find("femur_head_l"), std::string::npos) << thigh.err;
  EXPECT_EQ(std::count(thigh.err.begin(), thigh.err.end(), '\n'), 1) << thigh.err;
  const Outcome tail = run("frames --bones tail " + knee.string(), dir);
  EXPECT_EQ(tail.status, 2);
  EXPECT_NE(tail.err.find("bone 'tail'"), std::string::npos) << tail.err;
}

TEST(Cli, FramesOnACompleteAnatomyIsUnchangedByteForByte) {
  TempDir dir;
  const Outcome r = run("frames --builtin -q", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  auto frames = osteon::compute_frames(osteon::generate_skeleton().anatomy, osteon::builtin_recipe());
  ASSERT_TRUE(frames);
  EXPECT_EQ(r.out, osteon::frames_to_json(*frames));  // the strict computation's JSON, no "skipped"
  EXPECT_EQ(r.out.find("skipped"), std::string::npos);
  EXPECT_TRUE(r.err.empty()) << r.err;
  const Outcome all = run("frames --builtin -q --bones hips,thigh_l,shin_r", dir);
  ASSERT_EQ(all.status, 0) << all.err;
  EXPECT_EQ(all.out, r.out);
}

TEST(Cli, FramesWithNoComputableBoneExitsTwoNamingTheMissingRegions) {
  TempDir dir;
  dir.write("a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n");
  const auto m = dir.write("m.json", R"({"format": "osteon-anatomy/1", "meshes": ["a.obj"], "regions": {"pelvis": [0, 1, 2]}})");
  const Outcome r = run("frames " + m.string(), dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("no bone can be computed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("region 'l4_body'"), std::string::npos) << r.err;
}
}  // namespace
