// The embedding API (osteon/bridge/pipeline.hpp): the pipeline driven one cycle at a time from a
// host loop (simulated time: exact values), its own loop thread read from another thread through
// the snapshot (TSan: label unit, name Pipeline* in the tsan preset's filter), errors as values.
#include <osteon/bridge/pipeline.hpp>
#include <osteon/hil_mocks/mock_mannequin_transports.hpp>
#include <osteon/hil_mocks/simulated_mannequin.hpp>
#include "../anatomy/test_util.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <malloc.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

namespace {
using namespace osteon;
constexpr std::int64_t kMs = 1'000'000;

std::unique_ptr<Pipeline> demo(osteon::MockMannequinTransports& t) {
  auto p = Pipeline::parse(osteon::demo_config_text(), "<built-in demo>", ".", &t);
  EXPECT_TRUE(p) << p.error().message;
  return p ? std::move(*p) : nullptr;
}

TEST(PipelineHostLoop, EveryCycleIsInTheSnapshotExactlyAsTheStateHasIt) {
  osteon::MockMannequinTransports t;
  auto p = demo(t);
  ASSERT_TRUE(p);
  auto snap = std::make_unique<CycleSnapshot>();
  EXPECT_FALSE(p->latest(*snap));  // no cycle yet
  const std::int64_t t0 = 2'000'000'000;
  std::size_t readings = 0;
  for (int k = 0; k < 400; ++k) readings += p->cycle(t0 + k * kMs);
  ASSERT_TRUE(p->latest(*snap));
  const auto& m = p->model();
  EXPECT_EQ(snap->seq, 400u);
  EXPECT_EQ(snap->t_ns, t0 + 399 * kMs);
  EXPECT_EQ(snap->bone_count, m.bone_count);
  EXPECT_EQ(snap->channel_count, m.channel_count);
  EXPECT_EQ(snap->dof_count, m.dof_count);
  EXPECT_EQ(snap->transport_count, 1u);
  // The demo's mock mannequin sends every channel every cycle (reference protocol, 8 frames).
  EXPECT_EQ(snap->transports[0].readings, m.channel_count);
  EXPECT_EQ(snap->transports[0].state, osteon::LinkState::up);
  EXPECT_EQ(snap->transports[0].link.received, 400u * 8u);
  EXPECT_EQ(readings, 400u * m.channel_count);
  EXPECT_EQ(snap->loop.readings, readings);
  const auto& st = p->state();
  for (std::size_t b = 0; b < m.bone_count; ++b) {
    EXPECT_EQ(snap->bones[b].position[0], st.bones[b].position.x) << m.bone_names[b];
    EXPECT_EQ(snap->bones[b].position[1], st.bones[b].position.y);
    EXPECT_EQ(snap->bones[b].position[2], st.bones[b].position.z);
    EXPECT_EQ(snap->bones[b].orientation[0], st.bones[b].orientation.w);
    EXPECT_EQ(snap->bones[b].orientation[3], st.bones[b].orientation.z);
    EXPECT_EQ(snap->bones[b].flags, st.bones[b].flags);
  }
  for (std::size_t d = 0; d < m.dof_count; ++d) EXPECT_EQ(snap->dof[d], st.dof[d]);
  for (std::size_t c = 0; c < m.channel_count; ++c) {
    EXPECT_EQ(snap->channels[c].health, ChannelHealth::fresh) << m.channel_names[c];
    EXPECT_EQ(snap->channels[c].raw, st.channels[c].last_raw);
    EXPECT_EQ(snap->channels[c].filtered, st.channels[c].filtered);
    EXPECT_EQ(snap->channels[c].last_ns, t0 + 399 * kMs);
  }
  // The walking mannequin moved the knees: the snapshot's DOFs are not at neutral.
  double moved = 0.0;
  for (std::size_t d = 0; d < m.dof_count; ++d) moved = std::max(moved, std::abs(snap->dof[d]));
  EXPECT_GT(moved, 0.1);
  // 100 ms without cycles' readings: the channels go stale in the snapshot (stale timeout 50 ms).
  p->mannequin().sources.clear();
  p->cycle(t0 + 500 * kMs);
  ASSERT_TRUE(p->latest(*snap));
  EXPECT_EQ(snap->seq, 401u);
  EXPECT_EQ(snap->transport_count, 0u);
  for (std::size_t c = 0; c < m.channel_count; ++c) EXPECT_EQ(snap->channels[c].health, ChannelHealth::stale);
  EXPECT_EQ(snap->stale_channels, m.channel_count);
}

TEST(PipelineOwnThread, ALoopThreadAndAReaderThreadNeverSeeATornSnapshot) {
  osteon::MockMannequinTransports t;
  auto p = demo(t);
  ASSERT_TRUE(p);
  auto reader = p->add_snapshot_reader();
  ASSERT_TRUE(reader);
  LoopOptions lo = p->mannequin().loop;
  lo.priority = 0;
  lo.lock_memory = false;
  lo.rate_hz = 2000.0;
  std::atomic<bool> done{false};
  std::uint64_t taken = 0, last_seq = 0, bad = 0;
  std::thread consumer([&] {  // the DDS output / operator page pattern: its own reader
    while (!done.load()) {
      if ((*reader)->take()) {
        const CycleSnapshot& s = (*reader)->front();
        if (s.seq < last_seq || s.loop.cycles != s.seq) ++bad;
        for (std::uint32_t b = 0; b < s.bone_count; ++b) {
          const auto& q = s.bones[b].orientation;
          if (std::abs(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] - 1.0) > 1e-9) ++bad;
        }
        last_seq = s.seq;
        ++taken;
      }
      std::this_thread::yield();
    }
  });
  ASSERT_TRUE(p->start(lo, 600));
  EXPECT_FALSE(p->start(lo, 600));  // once
  EXPECT_FALSE(p->add_outputs({}));  // not while it runs: an error value, not an exception
  auto snap = std::make_unique<CycleSnapshot>();
  std::uint64_t latest_seen = 0;
  for (int i = 0; i < 2000 && p->running(); ++i) {  // a third thread: latest()
    if (p->latest(*snap)) {
      EXPECT_GE(snap->seq, latest_seen);
      latest_seen = snap->seq;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(p->wait(10'000));
  done.store(true);
  consumer.join();
  p->stop();
  EXPECT_EQ(p->stats().cycles.load(), 600u);
  ASSERT_TRUE(p->latest(*snap));
  EXPECT_EQ(snap->seq, 600u);
  EXPECT_EQ(snap->loop.cycles, 600u);
  EXPECT_EQ(snap->loop.rate_hz, 2000.0);
  EXPECT_EQ(bad, 0u);
  EXPECT_GT(taken, 0u);
  EXPECT_GT(latest_seen, 0u);
  EXPECT_EQ(p->cycle(1), 0u);  // started once: the loop thread owned the cycle
}

TEST(PipelineErrors, BadConfigsAndMissingDevicesAreValuesNamingTheKey) {
  auto bad = Pipeline::parse("format = \"osteon-mannequin/1\"\n[anatomy]\nbuiltin = true\n", "m.toml", ".");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("m.toml"), std::string::npos) << bad.error().message;
  // kind = "mock" with the real drivers only: refused, naming the transport.
  auto real = Pipeline::parse(osteon::demo_config_text(), "demo.toml", ".");
  ASSERT_FALSE(real);
  EXPECT_NE(real.error().message.find("transports[0]"), std::string::npos) << real.error().message;
  auto missing = Pipeline::load("/nonexistent/mannequin.toml");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("/nonexistent/mannequin.toml"), std::string::npos);
}

// ---- the --stats JSON: built with nlohmann::json, every name escaped ----

TEST(PipelineStats, ATransportNameWithAQuoteAndABackslashParsesBack) {
  // tests/data/mannequins/can.toml with its CAN interface renamed to can"0\x (a TOML literal
  // string), every transport simulated: the name reaches --stats in the source's describe().
  const auto path = std::filesystem::path(OSTEON_SOURCE_DIR) / "tests/data/mannequins/can.toml";
  std::ifstream in(path);
  std::ostringstream buf;
  buf << in.rdbuf();
  std::string text = buf.str();
  const std::string line = R"(interface = "can0")";
  const auto at = text.find(line);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, line.size(), R"(interface = 'can"0\x')");
  auto sim = osteon::SimulatedMannequin::create(text, path.string());
  ASSERT_TRUE(sim) << sim.error().message;
  auto p = Pipeline::parse(text, path.string(), path.parent_path(), sim->get());
  ASSERT_TRUE(p) << p.error().message;
  const std::int64_t t0 = 2'000'000'000;
  for (int k = 0; k < 50; ++k) (void)(*p)->cycle(t0 + k * kMs);
  const std::string json = (*p)->stats_json();
  const auto j = nlohmann::json::parse(json);  // throws (fails the test) if the name broke it
  ASSERT_EQ(j.at("sources").size(), 1u);
  const auto& src = j["sources"][0];
  EXPECT_EQ(src.at("describe").get<std::string>(), R"(SocketCAN can"0\x)");
  EXPECT_EQ(src.at("state").get<std::string>(), "up");
  EXPECT_EQ(src.at("counters").at("kind").get<std::string>(), "can");
  EXPECT_GT(src["counters"].at("decoded").get<std::uint64_t>(), 0u);
  EXPECT_TRUE(j.at("link_events").is_array());
  // The fields in the order they always had (tools read them by name; people read the file);
  // fields added later come after them.
  std::vector<std::string> keys;
  const auto ordered = nlohmann::ordered_json::parse(json);
  for (auto it = ordered.begin(); it != ordered.end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"cycles", "overruns", "readings", "stale_channels", "faulted_channels",
                                            "backward_readings", "sources", "link_events", "sleep_errors", "seccomp"}));
  // The loop thread's allow-list: off unless asked for (LoopOptions::seccomp, [loop] seccomp).
  EXPECT_EQ(j.at("seccomp").at("mode").get<std::string>(), "off");
  EXPECT_FALSE(j["seccomp"].at("installed").get<bool>());
  EXPECT_TRUE(j["seccomp"].at("trapped_calls").is_array());
}

// An embedder's Source: its describe() and stats_json() are its own text.
class OddSource final : public Source {
 public:
  explicit OddSource(std::string stats) : stats_(std::move(stats)) {}
  std::size_t poll(std::span<Reading>, std::int64_t) noexcept override { return 0; }
  std::string describe() const override { return "odd \"source\" at C:\\dev\n"; }
  LinkState state() const noexcept override { return LinkState::down; }
  LinkCounters counters() const noexcept override { return {}; }
  RecordedTransport stream() const override { return {StreamKind::can, "odd"}; }
  std::string stats_json() const override { return stats_; }

 private:
  std::string stats_;
};

TEST(PipelineStats, AnEmbeddersSourceIsEscapedAndItsStatsTakenAsData) {
  Mannequin m;
  m.sources.push_back(std::make_unique<OddSource>(R"({"kind": "odd", "name": "a\"b"})"));
  m.sources.push_back(std::make_unique<OddSource>("not json {"));
  LoopStats stats;
  stats.cycles = 7;
  const LinkEvent events[] = {{123, 1, LinkState::down}};
  const auto j = nlohmann::json::parse(stats_json(m, stats, events));
  EXPECT_EQ(j.at("cycles").get<int>(), 7);
  ASSERT_EQ(j.at("sources").size(), 2u);
  EXPECT_EQ(j["sources"][0].at("describe").get<std::string>(), "odd \"source\" at C:\\dev\n");
  EXPECT_EQ(j["sources"][0].at("state").get<std::string>(), "down");
  EXPECT_EQ(j["sources"][0].at("counters").at("name").get<std::string>(), "a\"b");
  // Text that is not JSON is kept, as a string, and the document still parses.
  EXPECT_EQ(j["sources"][1].at("counters").at("invalid_json").get<std::string>(), "not json {");
  ASSERT_EQ(j.at("link_events").size(), 1u);
  EXPECT_EQ(j["link_events"][0].at("t_ns").get<int>(), 123);
  EXPECT_EQ(j["link_events"][0].at("source").get<int>(), 1);
  EXPECT_EQ(j["link_events"][0].at("state").get<std::string>(), "down");
}

// Every SIGHUP installs a recalibrated copy of the model. The replaced copies are freed by the
// reloading thread once no cycle can use them, while the pipeline's own loop thread keeps
// stepping (TSan runs this: name Pipeline*), so memory stays flat over 1,000 reloads: the live
// model count and the C heap's bytes in use (mallinfo2) do not grow with the reloads.
TEST(PipelineReload, ReplacedModelsAreFreedSoMemoryStaysFlatOver1000Reloads) {
  osteon::test::TempDir dir;
  std::string text(osteon::demo_config_text());
  text.replace(text.find("[[transports]]"), 0, "[calibration]\nfile = \"cal.toml\"\n\n");
  const auto cal = dir.path() / "cal.toml";
  ASSERT_TRUE(save_calibration({{{"knee_l", 2048.0}}}, cal));
  osteon::MockMannequinTransports t;
  auto p = Pipeline::parse(text, "demo.toml", dir.path(), &t);
  ASSERT_TRUE(p) << p.error().message;
  Mannequin& m = (*p)->mannequin();
  const std::size_t knee = *(*p)->model().channel_index("knee_l");
  LoopOptions lo;
  lo.rate_hz = 4000.0;
  lo.priority = 0;
  lo.lock_memory = false;
  ASSERT_TRUE((*p)->start(lo));
  std::size_t most = 0;
  [[maybe_unused]] std::size_t heap_at_100 = 0;
  [[maybe_unused]] std::size_t heap_at_1000 = 0;
  for (int k = 1; k <= 1000; ++k) {
    if (k % 100 == 0) {
      ASSERT_TRUE(save_calibration({{{"knee_l", 2048.0 + k}}}, cal));
    }
    ASSERT_TRUE((*p)->reload_calibration());
    most = std::max(most, live_models(m));
    // Two cycles later every cycle that may run started after this reload (one loop thread).
    const std::uint64_t c0 = (*p)->stats().cycles.load();
    for (int i = 0; i < 20000 && (*p)->stats().cycles.load() < c0 + 2; ++i) std::this_thread::sleep_for(std::chrono::microseconds(100));
    ASSERT_GE((*p)->stats().cycles.load(), c0 + 2) << "the loop stalled";
    if (k == 100) heap_at_100 = mallinfo2().uordblks;
    if (k == 1000) heap_at_1000 = mallinfo2().uordblks;
  }
  // The loop steps with the newest zero.
  EXPECT_EQ((*p)->model().channels[knee].zero_offset, 3048.0);
  const std::uint64_t before = (*p)->stats().cycles.load();
  for (int i = 0; i < 2000 && (*p)->stats().cycles.load() < before + 20; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_GE((*p)->stats().cycles.load(), before + 20);
  (*p)->stop();
  reclaim_models(m);
  EXPECT_EQ(live_models(m), 2u);  // the loaded model and the active copy
  // While the loop ran: the loaded model, the active copy, and the copy just replaced (a cycle
  // that started before the reload may still use it); every older one was freed.
  EXPECT_LE(most, 3u);
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)  // (their allocators are not glibc's)
  // 900 leaked copies would be 900 * sizeof(SkeletonModel) and more.
  EXPECT_LT(heap_at_1000, heap_at_100 + sizeof(SkeletonModel)) << heap_at_100 << " -> " << heap_at_1000;
#endif
}

}  // namespace

namespace {

// A sink that reads the skinning matrices from the state (as a skinning plugin would).
struct SkinningSink : osteon::PoseSink {
  std::uint64_t published = 0;
  void publish(const osteon::CycleSnapshot&) noexcept override { ++published; }
  [[nodiscard]] osteon::PoseOutputs pose_outputs() const noexcept override { return osteon::kOutputSkinningMatrix; }
};

// Outputs on demand through the embedding API: by default the fast path and the world pose
// only (the snapshot and every built-in output read nothing else); a sink's needs and the
// caller's request are added once, before the cycles; refused once the loop runs.
TEST(PipelineStepOptions, ChosenOnceByTheCallerAndTheSinks) {
  osteon::MockMannequinTransports t;
  auto p = demo(t);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->step_options(), (osteon::StepOptions{osteon::StepPath::fast, osteon::kOutputWorldPose}));
  ASSERT_TRUE(p->add_outputs({}));
  EXPECT_EQ(p->step_options().outputs, osteon::kOutputWorldPose);
  SkinningSink sink;
  ASSERT_TRUE(p->add_sink(sink));
  EXPECT_EQ(p->step_options().outputs, osteon::kOutputSkinningMatrix);
  ASSERT_TRUE(p->set_step_options({osteon::StepPath::reference, osteon::kOutputMatrices}));
  EXPECT_EQ(p->step_options(), (osteon::StepOptions{osteon::StepPath::reference,
                                                    static_cast<osteon::PoseOutputs>(osteon::kOutputMatrices | osteon::kOutputSkinningMatrix)}));
  EXPECT_FALSE(p->set_step_options({osteon::StepPath::fast, 0x40}));
  for (int k = 0; k < 50; ++k) p->cycle(2'000'000'000 + k * kMs);
  EXPECT_EQ(sink.published, 50u);
  const auto& st = p->state();
  for (std::size_t b = 0; b < p->model().bone_count; ++b) {
    const auto& pose = st.bones[b];
    const glm::dmat3 r = glm::mat3_cast(pose.orientation);
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(pose.rotation[i][k], r[i][k]);
    EXPECT_FALSE(std::isnan(pose.skinning[3][0]));
    EXPECT_TRUE(std::isnan(pose.angular_velocity.x));  // not requested by anyone
  }
  ASSERT_TRUE(p->start(10));
  EXPECT_FALSE(p->set_step_options({}));
  p->stop();
}

}  // namespace
