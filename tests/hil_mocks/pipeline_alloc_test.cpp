// Allocation guard: every real-time entry point runs with a counting global operator new /
// delete; any allocation inside the guarded region fails the test. (Works under ASan too:
// replacing operator new is allowed, and malloc itself is left alone.)
#include "mannequin_bench.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<bool> g_guard{false};
std::atomic<std::size_t> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  if (g_guard.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return ::operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (g_guard.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return ::operator new(n, t); }
void operator delete(void* p) noexcept {
  if (p != nullptr && g_guard.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  std::free(p);
}
void operator delete[](void* p) noexcept { ::operator delete(p); }
void operator delete(void* p, std::size_t) noexcept { ::operator delete(p); }
void operator delete[](void* p, std::size_t) noexcept { ::operator delete(p); }

namespace {

struct Guard {
  Guard() {
    g_allocations = 0;
    g_guard = true;
  }
  ~Guard() { g_guard = false; }
  static std::size_t count() { return g_allocations.load(); }
};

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
