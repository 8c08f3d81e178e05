// Allocation guard: every real-time entry point runs with a counting global operator new /
// delete; any allocation inside the guarded region fails the test. (Works under ASan too:
// replacing operator new is allowed, and malloc itself is left alone.)
#include "mannequin_bench.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

#include "../support/alloc_guard.hpp"

namespace {
using Guard = osteon::test::AllocGuard;

TEST(AllocPipeline, MannequinToPoseOverCanHidAndGpioAllocatesNothing) {
  for (auto transport : {osteon::test::Transport::can, osteon::test::Transport::canfd, osteon::test::Transport::hid}) {
    osteon::test::MannequinBench b(transport, transport == osteon::test::Transport::can);
    b.cycle(1'000'000);  // warm-up outside the guard
    std::size_t allocations = 0;
    {
      Guard g;
      for (int ms = 2; ms < 20'000; ++ms) {
        if (ms == 5000) b.bus.link().corrupt_next(3, 7);
        if (ms == 6000) b.bus.link().drop_next(100);
        if (ms == 7000) b.hid.unplug();
        if (ms == 7200) b.hid.replug();
        if (ms == 8000) b.bus.bus_off();
        if (ms == 8200) b.bus.restart();
        b.cycle(static_cast<std::int64_t>(ms) * 1'000'000);
      }
      allocations = Guard::count();
    }
    EXPECT_EQ(allocations, 0u);
    EXPECT_EQ(b.state->counters.cycles, 19'999u);
  }
}

}  // namespace
