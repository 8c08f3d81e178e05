// The mannequin config's includes, defaults, templates, overrides, outputs, every error at once
// and the resolved print (docs/mannequin-config.md), through osteon::bridge.
#include "../anatomy/test_util.hpp"

#include <osteon/bridge/bridge.hpp>
#include <osteon/rt_core/step.hpp>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

using osteon::ConfigReport;
using osteon::Error;
using osteon::Mannequin;
using osteon::SkeletonModel;
using osteon::test::TempDir;

const std::filesystem::path kSrc = OSTEON_SOURCE_DIR;
const char* const kExamples[] = {"can", "cia406", "demo", "gpio", "hid", "mixed"};

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

osteon::Result<Mannequin> load(const std::filesystem::path& p, ConfigReport& rep) {
  return osteon::load_mannequin(p, rep, /*open_devices=*/false);
}

// The resolved config without its comment lines (the overrides: they name the file).
std::string without_comments(const std::string& s) {
  std::istringstream in(s);
  std::string out, line;
  while (std::getline(in, line))
    if (!line.starts_with("#")) out += line + "\n";
  return out;
}

// Two resolved models, field by field: bones, joints, DOFs, channels (calibration), terms.
void expect_same_model(const SkeletonModel& a, const SkeletonModel& b, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.bone_count, b.bone_count);
  EXPECT_EQ(a.bone_names, b.bone_names);
  for (std::size_t i = 0; i < a.bone_count; ++i) {
    EXPECT_EQ(a.parent[i], b.parent[i]);
    EXPECT_EQ(a.joint_of_bone[i], b.joint_of_bone[i]);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(a.rest_local_position[i][k], b.rest_local_position[i][k]);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(a.rest_local_rotation[i][k], b.rest_local_rotation[i][k]);
  }
  ASSERT_EQ(a.joint_count, b.joint_count);
  for (std::size_t j = 0; j < a.joint_count; ++j) {
    const auto& x = a.joints[j];
    const auto& y = b.joints[j];
    EXPECT_EQ(x.bone, y.bone);
    EXPECT_EQ(x.type, y.type);
    EXPECT_EQ(x.dofs, y.dofs);
    EXPECT_EQ(x.first_dof, y.first_dof);
    EXPECT_EQ(x.stale, y.stale);
    EXPECT_EQ(x.return_time_ns, y.return_time_ns);
    for (std::size_t d = 0; d < x.axes.size(); ++d) {
      for (int k = 0; k < 3; ++k) EXPECT_EQ(x.axes[d][k], y.axes[d][k]);
      EXPECT_EQ(x.neutral[d], y.neutral[d]);
      EXPECT_EQ(x.lower[d], y.lower[d]);
      EXPECT_EQ(x.upper[d], y.upper[d]);
    }
  }
  ASSERT_EQ(a.dof_count, b.dof_count);
  ASSERT_EQ(a.channel_count, b.channel_count);
  EXPECT_EQ(a.channel_names, b.channel_names);
  for (std::size_t c = 0; c < a.channel_count; ++c) {
    SCOPED_TRACE(a.channel_names[c]);
    const auto& x = a.channels[c];
    const auto& y = b.channels[c];
    EXPECT_EQ(x.kind, y.kind);
    EXPECT_EQ(x.counts_per_rev, y.counts_per_rev);
    EXPECT_EQ(x.gear_ratio, y.gear_ratio);
    EXPECT_EQ(x.direction, y.direction);
    EXPECT_EQ(x.zero_offset, y.zero_offset);
    EXPECT_EQ(x.counter_bits, y.counter_bits);
    EXPECT_EQ(x.stale_timeout_ns, y.stale_timeout_ns);
    EXPECT_EQ(x.filter.kind, y.filter.kind);
    EXPECT_EQ(x.filter.cutoff_hz, y.filter.cutoff_hz);
    EXPECT_EQ(x.filter.min_cutoff_hz, y.filter.min_cutoff_hz);
    EXPECT_EQ(x.filter.beta, y.filter.beta);
    EXPECT_EQ(x.filter.d_cutoff_hz, y.filter.d_cutoff_hz);
  }
  ASSERT_EQ(a.term_count, b.term_count);
  for (std::size_t t = 0; t < a.term_count; ++t) {
    EXPECT_EQ(a.terms[t].dof, b.terms[t].dof);
    EXPECT_EQ(a.terms[t].channel, b.terms[t].channel);
    EXPECT_EQ(a.terms[t].gain, b.terms[t].gain);
  }
}

void expect_same_mannequin(const Mannequin& a, const ConfigReport& ra, const Mannequin& b, const ConfigReport& rb,
                           const std::string& what) {
  expect_same_model(*a.model, *b.model, what);
  EXPECT_EQ(a.loop.rate_hz, b.loop.rate_hz) << what;
  EXPECT_EQ(a.loop.priority, b.loop.priority) << what;
  EXPECT_EQ(a.loop.cpu, b.loop.cpu) << what;
  EXPECT_EQ(a.calibration_file.filename(), b.calibration_file.filename()) << what;
  // The rest (the sources: transports and their decoders' keys; outputs) as resolved data.
  EXPECT_EQ(without_comments(ra.resolved), without_comments(rb.resolved)) << what;
}

TEST(Config, TodaysSixExamplesLoadUnchanged) {
  for (const char* name : kExamples) {
    const auto p = kSrc / "tests/data/mannequins/legacy" / (std::string(name) + "-mannequin.toml");
    ConfigReport rep;
    auto m = load(p, rep);
    ASSERT_TRUE(m) << p << ": " << m.error().message;
    EXPECT_TRUE(rep.overrides.empty()) << p;  // no include: nothing overridden
    EXPECT_EQ(m->model->channel_count, 30u);
  }
}

TEST(Config, EachShortExampleIsUnder80LinesAndResolvesToTheOld400LineFile) {
  for (const char* name : kExamples) {
    const std::string file = std::string(name) + "-mannequin.toml";
    const auto short_path = kSrc / "examples" / file;
    const auto old_path = kSrc / "tests/data/mannequins/legacy" / file;
    const std::string text = slurp(short_path);
    EXPECT_LT(std::count(text.begin(), text.end(), '\n'), 80) << short_path;
    EXPECT_NE(text.find("\nrig = "), std::string::npos) << short_path;
    ConfigReport rs, ro;
    auto s = load(short_path, rs);
    auto o = load(old_path, ro);
    ASSERT_TRUE(s) << s.error().message;
    ASSERT_TRUE(o) << o.error().message;
    EXPECT_FALSE(rs.overrides.empty()) << short_path;
    expect_same_mannequin(*s, rs, *o, ro, file);
  }
}

TEST(Config, PrintRoundTripsToTheSameResolvedMannequin) {
  TempDir dir;
  for (const char* name : kExamples) {
    const auto p = kSrc / "examples" / (std::string(name) + "-mannequin.toml");
    ConfigReport r1;
    auto m1 = load(p, r1);
    ASSERT_TRUE(m1) << m1.error().message;
    ASSERT_FALSE(r1.resolved.empty());
    const auto printed = dir.write(std::string(name) + "-printed.toml", r1.resolved);
    ConfigReport r2;
    auto m2 = load(printed, r2);
    ASSERT_TRUE(m2) << name << ": " << m2.error().message << "\n" << r1.resolved;
    EXPECT_TRUE(r2.overrides.empty());  // self-contained
    expect_same_mannequin(*m1, r1, *m2, r2, name);
  }
}

constexpr const char* kHead = "format = \"osteon-mannequin/1\"\n[anatomy]\nbuiltin = true\n";
// Lines 1-4, the rig on line 2 (before any table).
std::string head(std::string_view rig) {
  return fmt::format("format = \"osteon-mannequin/1\"\nrig = \"{}\"\n[anatomy]\nbuiltin = true\n", rig);
}

TEST(Config, ThreeErrorsGiveThreeErrorsInOneRunWithTheirLocationAsFields) {
  TempDir dir;
  const auto p = dir.write("three.toml", head("builtin") +  // lines 1-4
                                             "[loop]\n"             // 5
                                             "rate_hz = 0\n"        // 6
                                             "[outputs.udp]\n"      // 7
                                             "host = \"127.0.0.1\"\n"
                                             "port = 70000\n"       // 9
                                             "[[transports]]\n"
                                             "kind = \"mock\"\n"
                                             "[[channels]]\n"       // 12
                                             "name = \"knee_l\"\n"
                                             "direction = 2\n");    // 14
  ConfigReport rep;
  auto m = load(p, rep);
  ASSERT_FALSE(m);
  ASSERT_EQ(rep.errors.size(), 3u);
  for (const Error& e : rep.errors) EXPECT_EQ(e.file, p.string()) << e.message;
  auto find = [&](std::string_view key) -> const Error* {
    for (const Error& e : rep.errors)
      if (e.key == key) return &e;
    return nullptr;
  };
  const Error* rate = find("loop.rate_hz");
  const Error* port = find("outputs.udp.port");
  const Error* dir_err = find("direction");
  ASSERT_NE(rate, nullptr);
  ASSERT_NE(port, nullptr);
  ASSERT_NE(dir_err, nullptr);
  EXPECT_EQ(rate->line, 6u);
  EXPECT_EQ(port->line, 9u);
  EXPECT_EQ(dir_err->line, 14u);
  EXPECT_EQ(dir_err->channel, "knee_l");
  EXPECT_EQ(m.error().message, rep.errors.front().message);  // the first, returned
  for (const Error& e : rep.errors) EXPECT_NE(e.message.find(p.string()), std::string::npos) << e.message;
}

TEST(Config, LoopSeccompTakesTheThreeModesAndNamesTheLineOfAnyOther) {
  TempDir dir;
  std::ifstream in(std::filesystem::path(OSTEON_SOURCE_DIR) / "examples/demo-mannequin.toml");
  const std::string demo{std::istreambuf_iterator<char>(in), {}};
  const std::string anchor = "priority = 80\n";  // line 12, in [loop]
  ASSERT_NE(demo.find(anchor), std::string::npos);
  auto with = [&](std::string_view value) {
    std::string t = demo;
    t.replace(t.find(anchor), anchor.size(), anchor + "seccomp = " + std::string(value) + "\n");
    return t;
  };
  for (const auto& [text, mode] : {std::pair{"off", osteon::SeccompMode::off}, std::pair{"trap", osteon::SeccompMode::trap},
                                   std::pair{"kill", osteon::SeccompMode::kill}}) {
    const auto p = dir.write(std::string("ok-") + text + ".toml", with(std::string("\"") + text + "\""));
    ConfigReport rep;
    auto m = load(p, rep);
    ASSERT_TRUE(m) << m.error().message;
    EXPECT_EQ(m->loop.seccomp, mode) << text;
  }
  for (const char* bad : {"\"strict\"", "1"}) {
    const auto p = dir.write("bad.toml", with(bad));
    ConfigReport rep;
    auto m = load(p, rep);
    ASSERT_FALSE(m) << bad;
    ASSERT_EQ(rep.errors.size(), 1u) << m.error().message;
    EXPECT_EQ(rep.errors[0].key, "loop.seccomp");
    EXPECT_EQ(rep.errors[0].line, 13u);
    EXPECT_NE(rep.errors[0].message.find("\"trap\""), std::string::npos) << rep.errors[0].message;
  }
}

TEST(Config, AnErrorInsideAnIncludedRigNamesThatFile) {
  TempDir dir;
  const auto rig = dir.write("rig.toml",
                             "[[channels]]\nname = \"a\"\n\n[[channels]]\nname = \"b\"\ncounts_per_rev = -1\n");
  const auto p = dir.write("m.toml", head("rig.toml") + "[[transports]]\nkind = \"mock\"\n");
  ConfigReport rep;
  ASSERT_FALSE(load(p, rep));
  ASSERT_EQ(rep.errors.size(), 1u);
  EXPECT_EQ(rep.errors[0].file, rig.string());
  EXPECT_EQ(rep.errors[0].line, 6u);
  EXPECT_EQ(rep.errors[0].key, "counts_per_rev");
  EXPECT_EQ(rep.errors[0].channel, "b");
}

TEST(Config, AMissingRigFileIsAnErrorAtTheRigKey) {
  TempDir dir;
  const auto p = dir.write("m.toml", head("no-such-rig.toml") + "[[transports]]\nkind = \"mock\"\n");
  ConfigReport rep;
  ASSERT_FALSE(load(p, rep));
  ASSERT_FALSE(rep.errors.empty());
  EXPECT_EQ(rep.errors[0].key, "rig");
  EXPECT_EQ(rep.errors[0].line, 2u);
  EXPECT_EQ(rep.errors[0].kind, osteon::ErrorKind::io);
}

TEST(Config, ARelativeRigResolvesAgainstTheExamplesFolderToo) {
  TempDir dir;  // no builtin-rig.toml here: the source tree's examples/ has it
  const auto p = dir.write("m.toml", head("builtin-rig.toml") + "[[transports]]\nkind = \"mock\"\n"
                                     "[channel_defaults]\nzero_offset = 2048\n"
                                     "[[channels]]\nname = \"elbow_l\"\ncounts_per_rev = 4096\n"
                                     "[[channels]]\nname = \"elbow_r\"\ncounts_per_rev = 4096\n");
  ConfigReport rep;
  auto m = load(p, rep);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->model->channel_count, 30u);
}

TEST(Config, OverridesAreListedDefaultsAndTemplatesApplyDuplicatesInOneFileStayErrors) {
  TempDir dir;
  const auto p = dir.write("m.toml", head("builtin") +  // lines 1-4
                                         "[channel_defaults]\nstale_timeout_ms = 20\n"  // 5-6
                                         "[channel_templates.slow]\nstale_timeout_ms = 200\ndirection = -1\n"
                                         "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n"
                                         "[[channels]]\n"                             // 13
                                         "name = \"knee_l\"\n"
                                         "template = \"slow\"\n"
                                         "zero_offset = 2048\n"
                                         "[[channels]]\n"                             // 17
                                         "name = \"extra\"\n");
  ConfigReport rep;
  auto m = load(p, rep);
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_EQ(rep.overrides.size(), 1u);
  EXPECT_EQ(rep.overrides[0].what, "channel 'knee_l'");
  EXPECT_EQ(rep.overrides[0].file, p.string());
  EXPECT_EQ(rep.overrides[0].line, 13u);
  const auto& model = *m->model;
  EXPECT_EQ(model.channel_count, 31u);  // extended by 'extra'
  const auto knee = *model.channel_index("knee_l");
  EXPECT_EQ(model.channels[knee].stale_timeout_ns, 200'000'000);  // the template over the defaults
  EXPECT_EQ(model.channels[knee].direction, -1.0);
  EXPECT_EQ(model.channels[knee].zero_offset, 2048.0);  // its own key
  const auto hips = *model.channel_index("hips_flexion");  // an included channel: the defaults,
  EXPECT_EQ(model.channels[hips].stale_timeout_ns, 50'000'000);  // but not over its own key
  EXPECT_EQ(model.channels[*model.channel_index("extra")].stale_timeout_ns, 20'000'000);
  // Two channels of one name in one file: an error, not an override.
  const auto q = dir.write("dup.toml", std::string(kHead) + "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n"
                                                            "[[channels]]\nname = \"a\"\n[[channels]]\nname = \"a\"\n");
  ConfigReport r2;
  EXPECT_FALSE(load(q, r2));
  EXPECT_TRUE(r2.overrides.empty());
  // An unknown template.
  const auto t = dir.write("tpl.toml", head("builtin") + "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n"
                                                            "[[channels]]\nname = \"knee_l\"\ntemplate = \"nope\"\n");
  ConfigReport r3;
  ASSERT_FALSE(load(t, r3));
  ASSERT_EQ(r3.errors.size(), 1u);
  EXPECT_EQ(r3.errors[0].key, "template");
  EXPECT_EQ(r3.errors[0].channel, "knee_l");
  EXPECT_EQ(r3.errors[0].line, 10u);
}

TEST(Config, OutputsTablesParseIntoTheFlagsAndAFlagOverridesItsTable) {
  TempDir dir;
  const auto p = dir.write("m.toml", head("builtin") + "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n"
                                                          "[outputs.poses]\npath = \"poses.jsonl\"\n"
                                                          "[outputs.udp]\nhost = \"10.0.0.2\"\nport = 9000\n"
                                                          "[outputs.igtl]\nport = 18944\n"
                                                          "[outputs.shm]\nname = \"sim\"\n");
  ConfigReport rep;
  auto m = load(p, rep);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->outputs.poses, (dir.path() / "poses.jsonl").string());
  EXPECT_EQ(m->outputs.udp, "10.0.0.2:9000");
  EXPECT_EQ(m->outputs.igtl, "18944");
  EXPECT_EQ(m->outputs.shm, "sim");
  osteon::OutputFlags flags;
  flags.udp = "127.0.0.1:7000";
  const auto merged = m->outputs.merged_over(flags);
  EXPECT_EQ(merged.udp, "127.0.0.1:7000");
  EXPECT_EQ(merged.shm, "sim");
  EXPECT_EQ(merged.poses, m->outputs.poses);
  // address = "HOST:PORT", and the errors.
  const auto q = dir.write("a.toml", head("builtin") + "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n"
                                                          "[outputs.udp]\naddress = \"localhost:9001\"\n"
                                                          "[outputs.igtl]\naddress = \"0.0.0.0:18945\"\n");
  ConfigReport r2;
  auto m2 = load(q, r2);
  ASSERT_TRUE(m2) << m2.error().message;
  EXPECT_EQ(m2->outputs.udp, "localhost:9001");
  EXPECT_EQ(m2->outputs.igtl, "0.0.0.0:18945");
  const auto bad = dir.write("b.toml", head("builtin") + "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n"
                                                            "[outputs.udp]\nport = 9000\n"       // 8-9: no host
                                                            "[outputs.radio]\nfreq = 1\n"        // 10
                                                            "[outputs.shm]\n");                   // 12: no name
  ConfigReport r3;
  ASSERT_FALSE(load(bad, r3));
  ASSERT_EQ(r3.errors.size(), 3u);  // (in the order of the tables' names)
  EXPECT_EQ(r3.errors[0].key, "outputs.radio");
  EXPECT_EQ(r3.errors[0].line, 10u);
  EXPECT_EQ(r3.errors[1].key, "outputs.shm.name");
  EXPECT_EQ(r3.errors[2].key, "outputs.udp.host");
}

TEST(Config, DdsOutputTableParsesAndTheDdsFlagsOverrideIt) {
  TempDir dir;
  const auto p = dir.write("d.toml", head("builtin") + "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n"
                                                          "[outputs.dds]\ndomain = 3\npartition = \"ward\"\n"
                                                          "mannequin_id = \"bed-1\"\nworld_frame = \"room\"\nrate_hz = 100\n"
                                                          "liveliness_ms = 250\n");
  ConfigReport rep;
  auto m = load(p, rep);
  ASSERT_TRUE(m) << m.error().message;
  const osteon::DdsFlags& d = m->outputs.dds;
  EXPECT_TRUE(d.enabled);
  EXPECT_EQ(d.domain, 3u);
  EXPECT_EQ(d.partition, "ward");
  EXPECT_EQ(d.mannequin_id, "bed-1");
  EXPECT_EQ(d.world_frame, "room");
  EXPECT_EQ(d.rate_hz, 100.0);
  EXPECT_EQ(d.liveliness_ms, 250.0);
  osteon::OutputFlags flags;
  flags.dds.domain = 9;
  flags.dds.mannequin_id = "bed-2";
  const auto merged = m->outputs.merged_over(flags);
  EXPECT_TRUE(merged.dds.enabled);
  EXPECT_EQ(merged.dds.domain, 9u);
  EXPECT_EQ(merged.dds.mannequin_id, "bed-2");
  EXPECT_EQ(merged.dds.partition, "ward");
  EXPECT_EQ(merged.dds.rate_hz, 100.0);
  // No table: off, unless --dds.
  osteon::OutputFlags none;
  EXPECT_FALSE(none.merged_over(osteon::OutputFlags{}).dds.enabled);
  osteon::OutputFlags on;
  on.dds.enabled = true;
  EXPECT_TRUE(none.merged_over(on).dds.enabled);
  const auto bad = dir.write("e.toml", head("builtin") + "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n"
                                                            "[outputs.dds]\ndomain = -1\nrate_hz = 0\n");  // 9, 10
  ConfigReport r2;
  ASSERT_FALSE(load(bad, r2));
  ASSERT_EQ(r2.errors.size(), 2u);
  EXPECT_EQ(r2.errors[0].key, "outputs.dds.domain");
  EXPECT_EQ(r2.errors[0].line, 9u);
  EXPECT_EQ(r2.errors[1].key, "outputs.dds.rate_hz");
  EXPECT_EQ(r2.errors[1].line, 10u);
}

}  // namespace

namespace {

TEST(Config, AnIncludeCycleIsAnErrorNotALoop) {
  osteon::test::TempDir dir;
  dir.write("a.toml", "rig = \"b.toml\"\n");
  dir.write("b.toml", "rig = \"a.toml\"\n");
  const auto p = dir.write("m.toml", "format = \"osteon-mannequin/1\"\nrig = \"a.toml\"\n[anatomy]\nbuiltin = true\n"
                                     "[[transports]]\nkind = \"mock\"\n");
  ConfigReport rep;
  ASSERT_FALSE(load(p, rep));
  ASSERT_FALSE(rep.errors.empty());
  EXPECT_EQ(rep.errors[0].key, "rig");
  EXPECT_NE(rep.errors[0].message.find("a cycle?"), std::string::npos) << rep.errors[0].message;
}

}  // namespace

namespace {
TEST(Config, WebListenParsesRoundTripsThroughPrintAndNamesItsKeyWhenWrong) {
  TempDir dir;
  const std::string base = head("builtin") + "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n";
  const auto p = dir.write("m.toml", base + "[web]\nlisten = \"0.0.0.0:8080\"\n");
  ConfigReport rep;
  auto m = load(p, rep);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->web_listen, "0.0.0.0:8080");
  // osteon check --print keeps it: the printed config loads to the same listen address.
  const auto printed = dir.write("printed.toml", rep.resolved);
  ConfigReport rep2;
  auto m2 = load(printed, rep2);
  ASSERT_TRUE(m2) << m2.error().message << "\n" << rep.resolved;
  EXPECT_EQ(m2->web_listen, "0.0.0.0:8080");
  EXPECT_NE(rep.resolved.find("[web]"), std::string::npos);
  // No [web]: no page.
  const auto none = dir.write("none.toml", base);
  ConfigReport rep3;
  auto m3 = load(none, rep3);
  ASSERT_TRUE(m3);
  EXPECT_TRUE(m3->web_listen.empty());
  // Errors name web.listen (or the unknown key) and its line.
  for (const auto& [text, key] : {std::pair{"listen = \"localhost:8080\"", "web.listen"},
                                  std::pair{"listen = \"127.0.0.1:0\"", "web.listen"},
                                  std::pair{"listen = \"127.0.0.1:99999\"", "web.listen"},
                                  std::pair{"listen = 8080", "web.listen"}, std::pair{"port = 8080", "web.port"}}) {
    const auto bad = dir.write("bad.toml", base + "[web]\n" + text + "\n");
    ConfigReport r;
    auto b = load(bad, r);
    ASSERT_FALSE(b) << text;
    EXPECT_EQ(b.error().key, key) << text;
    EXPECT_EQ(b.error().line, 9U) << text << ": " << b.error().message;
  }
}
}  // namespace

namespace {
// The daemon's poses are metres: a config whose [anatomy] manifest is in millimetres (the
// built-in model's vertices times 1000, "units": "mm") gives the built-in model's rest frames,
// and the same posed bones, in metres.
TEST(Config, AMillimetreAnatomyGivesRestPositionsInMetres) {
  TempDir dir;
  auto sk = osteon::generate_skeleton();
  for (auto& v : sk.anatomy.mesh.vertices) v *= 1000.0;
  sk.anatomy.units = osteon::LengthUnit::millimetre;
  ASSERT_TRUE(osteon::write_skeleton(sk, dir.path() / "mm"));
  const std::string tail = "[[transports]]\nkind = \"can\"\ninterface = \"can0\"\n";
  const auto metre = dir.write("m.toml", head("builtin") + tail);
  const auto milli = dir.write("mm.toml", fmt::format("format = \"osteon-mannequin/1\"\nrig = \"builtin\"\n[anatomy]\n"
                                                      "manifest = \"mm/anatomy.json\"\n{}", tail));
  ConfigReport ra, rb;
  auto a = load(metre, ra);
  auto b = load(milli, rb);
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(b) << b.error().message;
  const SkeletonModel& ma = *a->model;
  const SkeletonModel& mb = *b->model;
  ASSERT_EQ(ma.bone_count, mb.bone_count);
  osteon::PoseState sa(ma), sb(mb);
  for (std::size_t d = 0; d < ma.dof_count; ++d) sa.dof[d] = sb.dof[d] = 0.3 * std::sin(static_cast<double>(d) + 1.0);
  osteon::forward_kinematics(ma, sa);
  osteon::forward_kinematics(mb, sb);
  for (std::size_t i = 0; i < ma.bone_count; ++i) {
    SCOPED_TRACE(ma.bone_names[i]);
    const double len = glm::length(ma.rest_world_position[i]);
    ASSERT_GT(len, 0.1);  // metres: the built-in patient is about 1.8 m tall
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(mb.rest_world_position[i][k], ma.rest_world_position[i][k], 1e-9 * len);
      EXPECT_NEAR(mb.rest_local_position[i][k], ma.rest_local_position[i][k], 1e-9 * len);
      EXPECT_NEAR(sb.bones[i].position[k], sa.bones[i].position[k], 1e-9 * len);  // the published poses
    }
  }
}
}  // namespace
