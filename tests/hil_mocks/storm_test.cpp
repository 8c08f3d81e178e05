// Storms in process, through the library's pipeline (Pipeline::cycle over SimulatedMannequin's
// mock transports, simulated time): a CAN queue of 100,000 foreign frames with error frames mixed
// in, a HID report flood, a 10,000-edge GPIO burst. Every cycle handles at most its source's work
// budget (README, "Work budgets"), the mannequin's own traffic is decoded or its loss counted, and
// the poses come back exact once the storm has drained. Each test also prints the worst cycle
// time under its storm beside the quiet worst of the same run (the README's table; reported, not
// asserted: the machine is shared). And a lost GPIO chip: its joints go stale per policy, its
// link state says so, and it comes back.
#include "simulated_pipeline.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

namespace {
using osteon::LinkState;
using osteon::test::Layout;
using osteon::test::SimulatedPipeline;
constexpr std::int64_t kMs = 1'000'000;

std::uint64_t u(const nlohmann::json& j, const char* key) { return j.at(key).get<std::uint64_t>(); }

struct Intake {
  std::int64_t worst_cycle_ns = 0;  // wall time of the slowest Pipeline::cycle call
  std::uint64_t most_items = 0;     // the most items one cycle took from the watched source
  double worst_steps = 0.0;         // |decoded - script| / resolution over fresh channels
  std::vector<std::int64_t> cycle_ns;  // every cycle's wall time
  // The 99th percentile of the cycles' wall times (the worst is mostly preemption on a shared machine).
  [[nodiscard]] std::int64_t p99() const {
    if (cycle_ns.empty()) return 0;
    std::vector<std::int64_t> v = cycle_ns;
    const auto k = static_cast<std::ptrdiff_t>(v.size() * 99 / 100);
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return v[static_cast<std::size_t>(k)];
  }
};

// Cycles [from, to) ms; `source`: the transport whose per-cycle intake is watched.
Intake run(SimulatedPipeline& b, int from, int to, std::size_t source) {
  Intake r;
  const auto& snap = *b.pipeline().mannequin().snapshot;
  std::uint64_t before = snap.transports[source].link.received;
  for (int ms = from; ms < to; ++ms) {
    const std::int64_t t = ms * kMs;
    const auto t0 = std::chrono::steady_clock::now();
    b.cycle(t);
    const auto dt = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
    r.worst_cycle_ns = std::max<std::int64_t>(r.worst_cycle_ns, dt);
    r.cycle_ns.push_back(dt);
    const std::uint64_t now = snap.transports[source].link.received;
    r.most_items = std::max(r.most_items, now - before);
    before = now;
    for (std::size_t c = 0; c < b.model().channel_count; ++c) {
      const auto& cs = b.state().channels[c];
      if (!cs.seen || t - cs.last_ns > 5 * kMs) continue;
      r.worst_steps = std::max(r.worst_steps, std::abs(b.decoded(c) - b.script(c, cs.last_ns)) / b.resolution(c));
    }
  }
  return r;
}

void report(const char* storm, const Intake& quiet, const Intake& storm_run) {
  const auto us = [](std::int64_t ns) { return static_cast<double>(ns) / 1e3; };
  std::printf("storm-report: %-5s worst cycle quiet %9.1f us, storm %9.1f us | p99 quiet %7.1f us, storm %7.1f us "
              "(x%.1f)\n",
              storm, us(quiet.worst_cycle_ns), us(storm_run.worst_cycle_ns), us(quiet.p99()), us(storm_run.p99()),
              quiet.p99() > 0 ? static_cast<double>(storm_run.p99()) / static_cast<double>(quiet.p99()) : 0.0);
}

TEST(StormCan, AHundredThousandForeignAndErrorFramesAreTakenAtMostABudgetACycle) {
  osteon::SimulatedMannequinOptions o;
  o.capacity = 131072;  // the storm's 100,000 frames fit in the queue
  SimulatedPipeline b(Layout::can, o);
  const std::size_t src = b.index("can");
  const Intake quiet = run(b, 1, 500, src);
  EXPECT_LE(quiet.worst_steps, 0.5 + 1e-9);
  // The storm: 75,000 frames of an id the mannequin does not use, 25,000 error frames.
  for (std::uint32_t i = 0; i < 100'000; ++i) {
    osteon::CanFrame f;
    f.id = i % 4 == 0 ? (0x20000000U /* CAN_ERR_FLAG */ | 0x004U) : 0x7F0U;
    f.len = 8;
    f.data[0] = static_cast<std::uint8_t>(i);
    f.t_ns = 500 * kMs - 1;
    ASSERT_TRUE(b.bus().push(f)) << i;
  }
  // 100,000 at 64 a cycle, the mannequin adding its 8: about 1,800 cycles to drain.
  const Intake storm = run(b, 500, 2600, src);
  EXPECT_LE(storm.most_items, osteon::CanBudget{}.frames);  // never more than the budget in one cycle
  EXPECT_EQ(storm.most_items, osteon::CanBudget{}.frames);  // and the budget was what held it
  const Intake after = run(b, 2600, 2900, src);
  EXPECT_LE(after.worst_steps, 0.5 + 1e-9);  // poses exact again
  EXPECT_EQ(b.state().counters.stale_channels, 0u);
  const auto c = b.can_stats();
  EXPECT_EQ(u(c, "unknown_id"), 75'000u);
  EXPECT_EQ(u(c, "not_data"), 25'000u);
  EXPECT_EQ(u(c, "dropped"), 0u);  // nothing overflowed: every own frame was decoded ...
  EXPECT_EQ(u(c, "decoded"), 8u * 2899u);  // ... 8 a cycle, none lost, none reordered
  EXPECT_EQ(u(c, "skipped") + u(c, "repeated") + u(c, "corrupted"), 0u);
  EXPECT_GT(u(c, "budget_stops"), 1500u);
  EXPECT_EQ(c.at("budget").at("max_frames").get<std::size_t>(), osteon::CanBudget{}.frames);
  report("can", quiet, storm);
}

TEST(StormCan, AStormThatOverflowsTheQueueIsCountedAsDropped) {
  SimulatedPipeline b(Layout::can);  // the default 4,096-frame queue
  const std::size_t src = b.index("can");
  (void)run(b, 1, 100, src);
  std::uint64_t refused = 0;
  for (std::uint32_t i = 0; i < 100'000; ++i) {
    osteon::CanFrame f;
    f.id = 0x7F0U;
    f.len = 8;
    f.t_ns = 100 * kMs - 1;
    if (!b.bus().push(f)) ++refused;
  }
  const Intake storm = run(b, 100, 400, src);
  EXPECT_LE(storm.most_items, osteon::CanBudget{}.frames);
  (void)run(b, 400, 600, src);
  const auto c = b.can_stats();
  EXPECT_GT(refused, 90'000u);
  // What the queue could not hold is counted (the mannequin's own frames that found it full too).
  EXPECT_GE(u(c, "dropped"), refused);
  EXPECT_EQ(u(c, "unknown_id") + refused, 100'000u);
  EXPECT_EQ(u(c, "decoded") + (u(c, "dropped") - refused), 8u * 599u);  // decoded, or counted as lost
  EXPECT_EQ(b.state().counters.stale_channels, 0u);
}

TEST(StormHid, AReportFloodIsTakenAtMostABudgetACycle) {
  osteon::SimulatedMannequinOptions o;
  o.capacity = 16384;
  SimulatedPipeline b(Layout::hid, o);
  const std::size_t src = b.index("hid");
  const Intake quiet = run(b, 1, 300, src);
  for (int i = 0; i < 10'000; ++i) {
    osteon::HidReport r;
    r.len = 64;
    r.data[0] = 0xEE;  // a report id the map does not know
    r.t_ns = 300 * kMs - 1;
    ASSERT_TRUE(b.hid().push(r)) << i;
  }
  const Intake storm = run(b, 300, 800, src);
  EXPECT_EQ(storm.most_items, osteon::kDefaultMaxReports);
  const Intake after = run(b, 800, 1000, src);
  EXPECT_LE(after.worst_steps, 0.5 + 1e-9);
  EXPECT_EQ(b.state().counters.stale_channels, 0u);
  const auto h = b.hid_stats();
  EXPECT_EQ(u(h, "unknown_report"), 10'000u);
  EXPECT_EQ(u(h, "dropped"), 0u);
  EXPECT_EQ(u(h, "accepted"), 999u);  // every own report, none lost
  EXPECT_GT(u(h, "budget_stops"), 300u);
  report("hid", quiet, storm);
}

TEST(StormGpio, ATenThousandEdgeBurstIsTakenAtMostABudgetACycleAndCountsNothingFalse) {
  osteon::SimulatedMannequinOptions o;
  o.capacity = 16384;
  SimulatedPipeline b(Layout::can_gpio, o);
  const std::size_t src = b.index("gpio");
  const Intake quiet = run(b, 1, 300, src);
  const auto before = b.quad_stats();
  // 5,000 glitch pairs on line A (away and back, 50 ns wide): 10,000 edges, net count 0.
  for (int i = 0; i < 5000; ++i) ASSERT_TRUE(b.lines().glitch(0, 299 * kMs + i * 100, 50)) << i;
  const Intake storm = run(b, 300, 400, src);
  EXPECT_EQ(storm.most_items, osteon::kDefaultMaxEdges);
  const Intake after = run(b, 400, 700, src);
  EXPECT_LE(after.worst_steps, 0.5 + 1e-9);  // the elbow's count is right: every edge was decoded
  const auto q = b.quad_stats();
  EXPECT_EQ(u(q, "illegal"), u(before, "illegal"));
  EXPECT_GE(u(q, "edges") - u(before, "edges"), 10'000u);
  const auto g = b.stats(src);
  EXPECT_EQ(u(g, "dropped"), 0u);
  EXPECT_GT(u(g, "budget_stops"), 35u);
  EXPECT_EQ(g.at("budget").at("max_edges").get<std::size_t>(), osteon::kDefaultMaxEdges);
  report("gpio", quiet, storm);
}

// A lost GPIO chip: before, QuadratureDecoder::readings stamped its channels fresh every cycle
// whatever the link did.
TEST(MannequinFaultsGpio, ALostChipMakesItsJointsStaleSaysSoInTheLinkStateAndComesBack) {
  SimulatedPipeline b(Layout::can_gpio);
  const std::size_t src = b.index("gpio");
  const std::size_t elbow = b.channel("elbow_l");
  const auto& snap = *b.pipeline().mannequin().snapshot;
  (void)run(b, 1, 300, src);
  ASSERT_EQ(snap.channels[elbow].health, osteon::ChannelHealth::fresh);
  b.lines().link().set_state(LinkState::down);  // the chip is gone
  (void)run(b, 300, 450, src);
  EXPECT_EQ(snap.transports[src].state, LinkState::down);
  EXPECT_EQ(snap.channels[elbow].health, osteon::ChannelHealth::stale);
  EXPECT_EQ(b.state().counters.stale_channels, 1u);  // only the encoder's joint: CAN carries the rest
  b.lines().link().set_state(LinkState::up);  // reopened
  (void)run(b, 450, 700, src);
  EXPECT_EQ(snap.transports[src].state, LinkState::up);
  EXPECT_EQ(snap.channels[elbow].health, osteon::ChannelHealth::fresh);
  EXPECT_EQ(b.state().counters.stale_channels, 0u);
  EXPECT_GE(snap.transports[src].link.reconnects, 1u);
}

}  // namespace
