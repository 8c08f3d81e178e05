// The bridge's real-time entry points under the allocation guard: one cycle (poll every
// source, step, publish to every output) with the recorder on, the recorder's calls for each
// stream kind, and the real-time log.
#include <osteon/bridge/bridge.hpp>
#include <osteon/hil_mocks/mock_mannequin_transports.hpp>
#include <osteon/bridge/outputs_sink.hpp>
#include <osteon/bridge/pipeline.hpp>
#include "../anatomy/test_util.hpp"
#include "../support/alloc_guard.hpp"

#include <gtest/gtest.h>

namespace {
using namespace osteon;
using osteon::test::AllocGuard;

TEST(BridgeAlloc, CycleWithRecorderOutputsAndLogAllocatesNothing) {
  osteon::test::TempDir dir;
  osteon::MockMannequinTransports demo_transports;
  auto m = parse_mannequin(osteon::demo_config_text(), "<built-in demo>", ".", true, &demo_transports);
  ASSERT_TRUE(m) << m.error().message;
  OutputFlags flags;
  flags.udp = "127.0.0.1:9";  // discard port: sends succeed or fail, counted either way
  flags.shm = "osteon-alloc-" + std::to_string(::getpid());
  flags.poses = (dir.path() / "poses.jsonl").string();
  auto sink = OutputsSink::create(flags, *m->model);
  ASSERT_TRUE(sink) << sink.error().message;
  RecorderOptions ro;
  ro.dir = dir.path() / "rec";
  auto rec = Recorder::start(ro, {m->sources[0]->stream(), {osteon::StreamKind::hid, "h"}, {osteon::StreamKind::gpio, "g"}});
  ASSERT_TRUE(rec);
  m->sources[0]->attach_recorder(rec->get(), 0);
  PoseSink* sinks[] = {sink->get()};
  auto state = std::make_unique<osteon::PoseState>(*m->model);
  std::array<osteon::Reading, 1024> buf{};
  RtLog log;
  run_cycle(*m, *state, buf, 1'000'000'000, sinks, rec->get());  // first cycle outside (lazy first-frame setup)
  std::size_t readings = 0;
  std::size_t count = 0;
  {
    AllocGuard guard;
    std::int64_t t = 1'000'000'000;
    osteon::HidReport hr;
    hr.len = 9;
    osteon::GpioEdge ge{1, 1, 5};
    for (int k = 0; k < 5000; ++k) {
      t += 1'000'000;
      readings += run_cycle(*m, *state, buf, t, sinks, rec->get());
      (*rec)->hid(1, std::span(&hr, 1));
      (*rec)->gpio(2, std::span(&ge, 1));
      if (k % 100 == 0) log.log(t, "transports[{}]: link {} -> {} at {:.3f} s", k, "up", "down", static_cast<double>(t) * 1e-9);
    }
    count = AllocGuard::count();
  }
  EXPECT_EQ(count, 0u);
  EXPECT_GT(readings, 5000u);
  std::size_t lines = 0;
  log.drain([&](const RtLogMessage& msg) {
    EXPECT_TRUE(msg.view().starts_with("transports[")) << msg.view();
    ++lines;
  });
  EXPECT_EQ(lines, 50u);
  (*rec)->stop();
  // Every cycle is written, unless the recorder's writer fell behind (a loaded machine): then
  // the items it had no room for are counted as lost, and the cycles whose end marker was lost
  // are merged into the next one (marked in cycles.log).
  const auto rc = (*rec)->counters();
  if (rc.lost == 0) {
    EXPECT_EQ(rc.cycles, 5001u);
  } else {
    EXPECT_LE(rc.cycles, 5001u);
    EXPECT_GT(rc.cycles, 0u);
  }
  (*sink)->stop();
}

// The embedding API's host-driven cycle: poll, step, the outputs, the snapshot into two readers.
TEST(BridgeAlloc, PipelineCycleWithOutputsAndSnapshotReadersAllocatesNothing) {
  osteon::test::TempDir dir;
  osteon::MockMannequinTransports demo_transports;
  auto p = Pipeline::parse(osteon::demo_config_text(), "<built-in demo>", ".", &demo_transports);
  ASSERT_TRUE(p) << p.error().message;
  OutputFlags flags;
  flags.poses = (dir.path() / "poses.jsonl").string();
  flags.udp = "127.0.0.1:9";
  ASSERT_TRUE((*p)->add_outputs(flags));
  auto reader = (*p)->add_snapshot_reader();
  ASSERT_TRUE(reader);
  auto snap = std::make_unique<CycleSnapshot>();
  std::int64_t t = 1'000'000'000;
  (*p)->cycle(t);  // first cycle outside (the outputs' lazy first-frame setup)
  std::size_t readings = 0, count = 0;
  {
    AllocGuard guard;
    for (int k = 0; k < 3000; ++k) {
      t += 1'000'000;
      readings += (*p)->cycle(t);
      if (k % 10 == 0) {  // a reader in the same thread: take() and latest() allocate nothing either
        (void)(*reader)->take();
        (void)(*p)->latest(*snap);
      }
    }
    count = AllocGuard::count();
  }
  EXPECT_EQ(count, 0u);
  EXPECT_EQ(readings, 3000u * (*p)->model().channel_count);
  EXPECT_EQ(snap->bone_count, (*p)->model().bone_count);
  (*p)->stop();
}

TEST(BridgeAlloc, GuardSelfTestCountsAnAllocation) {
  std::size_t count = 0;
  {
    AllocGuard guard;
    static int* volatile escape = nullptr;  // (a new/delete pair the compiler may not elide)
    escape = new int(3);
    delete escape;
    count = AllocGuard::count();
  }
  EXPECT_GE(count, 1u);
}

}  // namespace
