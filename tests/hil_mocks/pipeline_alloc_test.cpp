// Allocation guard: every real-time entry point runs with a counting global operator new /
// delete; any allocation inside the guarded region fails the test. (Works under ASan too:
// replacing operator new is allowed, and malloc itself is left alone.) Here: the library's
// cycle (Pipeline::cycle: sources, decoders, remaps, step, snapshot) on the simulated mannequin
// of each test config, through faults on every transport the config has.
#include "simulated_pipeline.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

#include "../support/alloc_guard.hpp"

#include <gtest/gtest.h>

namespace {
using Guard = osteon::test::AllocGuard;
using osteon::test::Layout;

TEST(AllocPipeline, MannequinToPoseOverCanHidAndGpioAllocatesNothing) {
  for (auto layout : {Layout::can_gpio, Layout::canfd, Layout::hid, Layout::mixed_gpio}) {
    SCOPED_TRACE(osteon::test::config_file(layout));
    osteon::test::SimulatedPipeline b(layout);
    osteon::MockCanBus* bus = b.has("can") ? &b.bus() : nullptr;
    osteon::MockHidDevice* hid = b.has("hid") ? &b.hid() : nullptr;
    osteon::MockGpioLines* lines = b.has("gpio") ? &b.lines() : nullptr;
    b.cycle(1'000'000);  // warm-up outside the guard
    std::size_t allocations = 0;
    std::uint64_t readings = 0;
    {
      Guard g;
      for (int ms = 2; ms < 20'000; ++ms) {
        const std::int64_t t = static_cast<std::int64_t>(ms) * 1'000'000;
        if (bus != nullptr && ms == 5000) bus->link().corrupt_next(3, 7);
        if (bus != nullptr && ms == 6000) bus->link().drop_next(100);
        if (hid != nullptr && ms == 6500) hid->link().corrupt_next(3, 100);
        if (hid != nullptr && ms == 7000) hid->unplug();
        if (hid != nullptr && ms == 7200) hid->replug();
        if (bus != nullptr && ms == 8000) bus->bus_off();
        if (bus != nullptr && ms == 8200) bus->restart();
        if (lines != nullptr && ms == 9000) lines->glitch(0, t - 500'000, 1000);
        readings += b.cycle(t);
      }
      allocations = Guard::count();
    }
    EXPECT_EQ(allocations, 0u);
    EXPECT_EQ(b.state().counters.cycles, 19'999u);
    EXPECT_GT(readings, 19'000u * b.full_readings());  // it did decode, through the faults
  }
}

}  // namespace
