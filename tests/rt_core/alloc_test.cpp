// Allocation guard: every real-time entry point runs with a counting global operator new /
// delete; any allocation inside the guarded region fails the test. (Works under ASan too:
// replacing operator new is allowed, and malloc itself is left alone.)
#include "test_model.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

#include "../support/alloc_guard.hpp"

namespace {
using Guard = osteon::test::AllocGuard;

TEST(AllocGuard, DetectsAnAllocation) {
  std::size_t seen = 0;
  {
    Guard g;
    auto v = std::make_unique<std::vector<int>>(100, 1);  // heap, and not elided
    seen = Guard::count() + static_cast<std::size_t>(v->at(3) - 1);
  }
  EXPECT_GE(seen, 1u);  // the guard can fail
}

TEST(AllocStep, HundredThousandCyclesOfTheFullModelAllocateNothing) {
  auto m = osteon::test::builtin_model(0.01);
  auto st = std::make_unique<osteon::PoseState>(*m);
  // Readings prepared before the guard: the caller owns every buffer.
  std::vector<osteon::Reading> readings(m->channel_count + 2);
  std::size_t allocations = 0;
  std::size_t degraded = 0;
  {
    Guard g;
    for (int cycle = 1; cycle <= 100'000; ++cycle) {
      const std::int64_t t = static_cast<std::int64_t>(cycle) * 1'000'000;
      for (std::size_t c = 0; c < m->channel_count; ++c) {
        const double a = 0.7 * std::sin(cycle * 1e-3 + static_cast<double>(c));
        readings[c] = {static_cast<std::uint16_t>(c), 0, osteon::test::raw_for(m->channels[c], a), t};
      }
      // Faults on the way: an unknown channel, a NaN, a faulted reading, a silent channel.
      readings[m->channel_count] = {9999, 0, 1.0, t};
      readings[m->channel_count + 1] = {3, (cycle % 100 == 0) ? osteon::kReadingFault : std::uint8_t{0},
                                        (cycle % 77 == 0) ? std::nan("") : 10.0, t};
      const std::size_t n = (cycle % 1000 < 100) ? 5 : readings.size();  // now and then, most go silent
      if (osteon::step(*m, *st, std::span(readings.data(), n), t) == osteon::StepStatus::degraded) ++degraded;
    }
    allocations = Guard::count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(degraded, 0u);  // the fault paths really ran
  EXPECT_EQ(st->counters.cycles, 100'000u);
}

// The default above is the fast path with the world pose; every output on, on both paths.
TEST(AllocStep, EveryOutputOnBothPathsAllocatesNothing) {
  auto m = osteon::test::builtin_model(0.01);
  for (const auto path : {osteon::StepPath::fast, osteon::StepPath::reference}) {
    auto st = std::make_unique<osteon::PoseState>(*m, osteon::StepOptions{path, osteon::kOutputAll});
    std::vector<osteon::Reading> readings(m->channel_count);
    std::size_t allocations = 0;
    {
      Guard g;
      for (int cycle = 1; cycle <= 20'000; ++cycle) {
        const std::int64_t t = static_cast<std::int64_t>(cycle) * 1'000'000;
        for (std::size_t c = 0; c < m->channel_count; ++c)
          readings[c] = {static_cast<std::uint16_t>(c), 0, osteon::test::raw_for(m->channels[c], 0.7 * std::sin(cycle * 1e-3 + static_cast<double>(c))), t};
        osteon::step(*m, *st, readings, t);
      }
      st->configure(*m, {path, osteon::kOutputWorldPose});  // load-time reconfiguration: no heap either
      allocations = Guard::count();
    }
    EXPECT_EQ(allocations, 0u) << osteon::step_path_name(path);
    EXPECT_FALSE(std::isnan(st->bones[0].orientation.w));
  }
}

TEST(AllocStep, PoseStateResetAndCalibrateAllocateNothing) {
  auto m = osteon::test::builtin_model();
  auto st = std::make_unique<osteon::PoseState>();
  osteon::ChannelState cs;
  std::size_t allocations = 0;
  {
    Guard g;
    st->reset(*m);
    for (int i = 0; i < 1000; ++i) osteon::calibrate_reading(m->channels[0], cs, i * 7.0, i);
    double q[3] = {0.1, 0.2, 0.3};
    auto r = osteon::joint_rotation(m->joints[0], q);
    (void)r;
    allocations = Guard::count();
  }
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
