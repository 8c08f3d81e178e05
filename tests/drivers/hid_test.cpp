// HID: hidapi open failures on this host, and the reconnect logic with an injected backend.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <osteon/drivers/hid.hpp>
#include <thread>
#include <vector>

namespace {

using osteon::HidReport;
using osteon::LinkState;
using Clock = std::chrono::steady_clock;

TEST(HidOpen, ANonexistentPathFailsCleanly) {
  auto t = osteon::open_hid({.path = "/dev/hidraw-osteon-missing"});
  ASSERT_FALSE(t.has_value());
  EXPECT_NE(t.error().message.find("/dev/hidraw-osteon-missing"), std::string::npos) << t.error().message;
  EXPECT_NE(t.error().message.find("cannot open"), std::string::npos) << t.error().message;
}

TEST(HidOpen, ANonexistentVendorProductFailsCleanly) {
  auto t = osteon::open_hid({.vendor_id = 0xdead, .product_id = 0xbeef, .serial = "X1"});
  ASSERT_FALSE(t.has_value());
  EXPECT_NE(t.error().message.find("dead:beef:X1"), std::string::npos) << t.error().message;
}

TEST(HidOpen, RefusesIncompleteOptions) {
  EXPECT_FALSE(osteon::open_hid(osteon::HidOptions{}).has_value());
  EXPECT_FALSE(osteon::open_hid({.path = "/dev/hidraw0", .report_bytes = 65}).has_value());
  EXPECT_FALSE(osteon::open_hid({.path = "/dev/hidraw0", .backoff_min_ns = 10, .backoff_max_ns = 5}).has_value());
}

TEST(HidBackoff, DoublesFromTheMinimumAndCapsAtTheMaximum) {
  constexpr std::int64_t ms = 1'000'000;
  const std::int64_t expected[] = {50, 100, 200, 400, 800, 1600, 2000, 2000};
  for (unsigned i = 0; i < 8; ++i) EXPECT_EQ(osteon::hid_backoff_delay_ns(i, 50 * ms, 2000 * ms), expected[i] * ms);
  EXPECT_EQ(osteon::hid_backoff_delay_ns(1000, 50 * ms, 2000 * ms), 2000 * ms);  // no overflow
}

// A fake device: the test thread queues reports; `gone` makes the next read fail like an unplug.
struct FakeDevice {
  std::atomic<int> pending{0};
  std::atomic<bool> gone{false};
  std::atomic<int> reported_length{0};  // bytes the fake claims to have read (> buffer: must be clamped)
  std::uint8_t next = 1;
};

int fake_read(void* d, std::uint8_t* buf, std::size_t len) noexcept {
  auto* f = static_cast<FakeDevice*>(d);
  if (f->gone.load()) return -1;
  if (f->pending.load() == 0) return 0;
  f->pending.fetch_sub(1);
  std::memset(buf, f->next++, len);
  const int claimed = f->reported_length.load();
  return claimed > 0 ? claimed : static_cast<int>(len);
}

struct FakeWorld {
  std::vector<FakeDevice*> devices;  // every device ever opened (owned here)
  std::atomic<int> fail_next{0};     // opens to fail before one succeeds
  std::atomic<bool> block{false};    // an open blocks while this is set
  std::atomic<int> closes{0};
  std::mutex m;
  std::vector<Clock::time_point> attempts;
  ~FakeWorld() {
    for (auto* d : devices) delete d;
  }
};
FakeWorld* g_world = nullptr;

osteon::HidBackend fake_backend(FakeWorld& w) {
  g_world = &w;
  osteon::HidBackend b;
  b.open = [&w](std::string& why) -> void* {
    {
      std::lock_guard lk(w.m);
      w.attempts.push_back(Clock::now());
    }
    while (w.block.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (w.fail_next.load() > 0) {
      w.fail_next.fetch_sub(1);
      why = "fake: no such device";
      return nullptr;
    }
    auto* d = new FakeDevice;
    std::lock_guard lk(w.m);
    w.devices.push_back(d);
    return d;
  };
  b.read = &fake_read;
  b.close = [](void*) noexcept { g_world->closes.fetch_add(1); };
  return b;
}

FakeDevice* current(FakeWorld& w) {
  std::lock_guard lk(w.m);
  return w.devices.back();
}

TEST(HidReconnect, ReadsReportsIntoTheCallersBuffer) {
  FakeWorld w;
  auto t = osteon::open_hid({.path = "/dev/fake", .report_bytes = 8}, fake_backend(w));
  ASSERT_TRUE(t.has_value()) << t.error().message;
  current(w)->pending = 3;
  current(w)->reported_length = 500;  // a device claiming more than asked: clamped
  std::array<HidReport, 2> out{};
  ASSERT_EQ((*t)->receive(out), 2u);
  EXPECT_EQ(out[0].len, 8);
  EXPECT_EQ(out[0].data[0], 1);
  EXPECT_EQ(out[0].data[8], 0);  // nothing beyond len
  EXPECT_EQ(out[1].data[7], 2);
  ASSERT_EQ((*t)->receive(out), 1u);
  EXPECT_EQ((*t)->receive(out), 0u);
  EXPECT_EQ((*t)->counters().received, 3u);
  EXPECT_EQ((*t)->state(), LinkState::up);
}

TEST(HidReconnect, UnplugThenFailedOpensWithBackoffThenBackUp) {
  FakeWorld w;
  constexpr std::int64_t ms = 1'000'000;
  auto t = osteon::open_hid({.path = "/dev/fake", .backoff_min_ns = 2 * ms, .backoff_max_ns = 8 * ms},
                            fake_backend(w));
  ASSERT_TRUE(t.has_value()) << t.error().message;
  w.fail_next = 4;
  const auto unplugged = Clock::now();
  current(w)->gone = true;
  std::array<HidReport, 4> out{};
  EXPECT_EQ((*t)->receive(out), 0u);
  EXPECT_EQ((*t)->state(), LinkState::down);
  EXPECT_EQ((*t)->counters().errors, 1u);
  // The cycle keeps calling receive(); it returns 0 until the thread hands a device over.
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while ((*t)->state() != LinkState::up && Clock::now() < deadline) {
    EXPECT_EQ((*t)->receive(out), 0u);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  ASSERT_EQ((*t)->state(), LinkState::up);
  EXPECT_EQ((*t)->counters().reconnects, 1u);
  EXPECT_EQ((*t)->failed_opens(), 4u);
  EXPECT_NE((*t)->last_error().find("/dev/fake: cannot reopen: fake: no such device"), std::string::npos);
  EXPECT_EQ(w.closes.load(), 1);  // the lost device was closed by the thread
  // Backoff schedule (lower bounds only): 2 ms after the loss, then 4, 8, 8, 8 ms between attempts.
  std::lock_guard lk(w.m);
  ASSERT_EQ(w.attempts.size(), 6u);  // the first open, 4 failures, 1 success
  const std::int64_t gaps[] = {2, 4, 8, 8, 8};
  auto since = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(b - a).count();
  };
  EXPECT_GE(since(unplugged, w.attempts[1]), gaps[0] * ms);
  for (std::size_t i = 2; i < w.attempts.size(); ++i)
    EXPECT_GE(since(w.attempts[i - 1], w.attempts[i]), gaps[i - 1] * ms) << "attempt " << i;
  // Reports from the new device.
  w.devices.back()->pending = 1;
  EXPECT_EQ((*t)->receive(out), 1u);
}

TEST(HidReconnect, ReceiveNeverWaitsForABlockedOpener) {
  FakeWorld w;
  auto t = osteon::open_hid({.path = "/dev/fake", .backoff_min_ns = 1'000'000}, fake_backend(w));
  ASSERT_TRUE(t.has_value());
  w.block = true;  // the next open hangs until the test releases it
  current(w)->gone = true;
  std::array<HidReport, 4> out{};
  (void)(*t)->receive(out);
  // Wait until the thread is inside the blocked open.
  while (true) {
    {
      std::lock_guard lk(w.m);
      if (w.attempts.size() >= 2) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // The open cannot return before we release it, so each of these returned without waiting for it.
  for (int i = 0; i < 100'000; ++i) ASSERT_EQ((*t)->receive(out), 0u);
  EXPECT_EQ((*t)->state(), LinkState::down);
  w.block = false;
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while ((*t)->state() != LinkState::up && Clock::now() < deadline) {
    (void)(*t)->receive(out);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  EXPECT_EQ((*t)->state(), LinkState::up);
}

TEST(HidReconnect, ShutdownJoinsTheThreadAndClosesTheDevice) {
  FakeWorld w;
  {
    auto t = osteon::open_hid({.path = "/dev/fake"}, fake_backend(w));
    ASSERT_TRUE(t.has_value());
  }
  EXPECT_EQ(w.closes.load(), 1);
}

}  // namespace
