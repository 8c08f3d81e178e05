// Allocation guard: every real-time entry point runs with a counting global operator new /
// delete; any allocation inside the guarded region fails the test. (Works under ASan too:
// replacing operator new is allowed, and malloc itself is left alone.) Here: the library's
// cycle (Pipeline::cycle: sources, decoders, remaps, step, snapshot) on the simulated mannequin
// of each test config, through faults on every transport the config has.
#include "simulated_pipeline.hpp"

#include <osteon/outputs/build_info.hpp>

#include <atomic>
#include <filesystem>
#include <unistd.h>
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

// The library's cycle with every output (pose lines, UDP, OpenIGTLink, shared memory) and the
// recorder attached, through link faults, storms and SIGHUP-style reloads between cycles: the
// cycle allocates nothing, C or C++ (the guard also counts malloc & co. and aligned new).
TEST(AllocPipeline, EveryOutputAndTheRecorderAllocateNothingInTheCycle) {
  osteon::SimulatedMannequinOptions so;
  so.capacity = 16384;
  osteon::test::SimulatedPipeline b(Layout::mixed_gpio, so);
  osteon::Pipeline& p = b.pipeline();
  const auto dir = std::filesystem::temp_directory_path() / ("osteon-alloc-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  osteon::OutputFlags outs;
  outs.poses = (dir / "poses.txt").string();
  outs.udp = "127.0.0.1:9";
  if constexpr (osteon::kHaveOpenIGTLink) outs.igtl = "127.0.0.1:0";  // (native builds only)
  outs.shm = "osteon-alloc-" + std::to_string(::getpid());
  ASSERT_TRUE(p.add_outputs(outs));
  osteon::RecorderOptions ro;
  ro.dir = dir / "rec";
  ASSERT_TRUE(p.record(ro));
  ASSERT_EQ(p.outputs()->outputs().size(), osteon::kHaveOpenIGTLink ? 4u : 3u);
  b.cycle(1'000'000);  // warm-up outside the guard
  std::size_t allocations = 0;
  std::uint64_t readings = 0;
  {
    Guard g;
    for (int ms = 2; ms < 3000; ++ms) {
      const std::int64_t t = static_cast<std::int64_t>(ms) * 1'000'000;
      if (ms == 500) b.bus().interface_down();
      if (ms == 600) b.bus().interface_up();
      if (ms == 700) b.hid().unplug();
      if (ms == 800) b.hid().replug();
      if (ms == 900) b.lines().link().set_state(osteon::LinkState::down);
      if (ms == 1000) b.lines().link().set_state(osteon::LinkState::up);
      if (ms == 1200)
        for (int i = 0; i < 5000; ++i) {  // a storm of foreign frames (this thread is the mock's producer)
          osteon::CanFrame f;
          f.id = 0x7F0;
          f.len = 8;
          f.t_ns = t - 1;
          (void)b.bus().push(f);
        }
      if (ms == 1500)
        for (int i = 0; i < 2000; ++i) (void)b.lines().glitch(0, t - 900'000 + i * 100, 50);
      readings += b.cycle(t);
    }
    allocations = Guard::count();
  }
  p.stop();
  std::filesystem::remove_all(dir);
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(readings, 2000u * b.full_readings() / 2);
  EXPECT_GT(p.recorder()->counters().cycles, 2000u);
  // Faster than real time: an output's queue may fill and drop (counted); each did take frames.
  for (const auto& o : p.outputs()->outputs()) EXPECT_GT(o->counters().published, 100u) << o->kind();
}

}  // namespace
