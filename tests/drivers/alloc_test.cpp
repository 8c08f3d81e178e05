// Allocation guard for the drivers' receive paths: every mock transport (with faults active) and
// the real drivers' receive code on a socketpair / pipes / an injected HID backend, under a
// counting global operator new / delete. Zero allocations allowed.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/gpio.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdlib>
#include <new>

#include "../support/alloc_guard.hpp"
#include <osteon/drivers/gpio.hpp>
#include <osteon/drivers/hid.hpp>
#include <osteon/drivers/socketcan.hpp>
#include <osteon/hil_mocks/mock_transports.hpp>
#include <vector>

namespace {
using Guard = osteon::test::AllocGuard;

TEST(AllocGuard, DetectsAnAllocation) {
  std::size_t seen = 0;
  {
    Guard g;
    auto v = std::make_unique<std::vector<int>>(100, 1);
    seen = Guard::count() + static_cast<std::size_t>(v->at(3) - 1);
  }
  EXPECT_GE(seen, 1u);
}

// Aligned operator new / delete and the C allocator are seen too (hidapi and libgpiod allocate
// in C). In a sanitizer build without malloc/free hooks only the C part is skipped, saying so.
TEST(AllocGuard, CountsAlignedNewAndTheCAllocator) {
  // Through an opaque use: the compiler may elide an unused new/delete or malloc/free pair.
  auto keep = [](void* p) { asm volatile("" : : "r"(p) : "memory"); };
  std::size_t aligned = 0, c_calls = 0;
  {
    Guard g;
    void* w = ::operator new(256, std::align_val_t{64});
    keep(w);
    ::operator delete(w, std::align_val_t{64});
    aligned = Guard::count();
  }
  EXPECT_EQ(aligned, 2u);  // the new and the delete, once each
  if (!Guard::counts_c_allocations()) GTEST_SKIP() << "sanitizer without malloc/free hooks: C allocations not counted";
  {
    Guard g;
    void* p = std::malloc(100);
    keep(p);
    p = std::realloc(p, 200);
    keep(p);
    std::free(p);
    void* q = std::calloc(4, 8);
    keep(q);
    std::free(q);
    void* r = nullptr;
    const int rc = ::posix_memalign(&r, 64, 100);
    keep(r);
    std::free(r);
    EXPECT_EQ(rc, 0);
    c_calls = Guard::count();
  }
  EXPECT_GE(c_calls, 7u);  // malloc, realloc, free, calloc, free, posix_memalign, free
}

TEST(AllocMocks, ReceiveOfEveryMockWithEveryFaultAllocatesNothing) {
  osteon::MockCanBus can(64);
  osteon::MockHidDevice hid(64);
  osteon::MockGpioLines gpio(4, 64);
  std::array<osteon::CanFrame, 8> cf{};
  std::array<osteon::HidReport, 8> hr{};
  std::array<osteon::GpioEdge, 8> ge{};
  std::size_t got = 0;
  std::size_t allocations = 0;
  {
    Guard g;
    for (int i = 0; i < 20'000; ++i) {
      const std::int64_t t = i * 1000;
      osteon::CanFrame f;
      f.id = static_cast<std::uint32_t>(i & 0x7ff);
      f.len = 8;
      f.t_ns = t;
      can.push(f);
      osteon::HidReport r;
      r.len = 16;
      r.t_ns = t;
      hid.push(r);
      gpio.set_level(static_cast<std::uint16_t>(i % 4), (i / 4) % 2 == 0, t);
      switch (i % 700) {
        case 0: can.link().drop_next(2), hid.link().drop_next(2), gpio.link().drop_next(2); break;
        case 100: can.link().duplicate_next(3), hid.link().duplicate_next(3), gpio.link().duplicate_next(3); break;
        case 200: can.link().corrupt_next(2, 5), hid.link().corrupt_next(2, 5), gpio.link().corrupt_next(2); break;
        case 300: can.link().freeze(true), hid.link().freeze(true), gpio.link().freeze(true); break;
        case 350: can.link().freeze(false), hid.link().freeze(false), gpio.link().freeze(false); break;
        case 400: can.link().delay(5000), hid.link().delay(5000), gpio.link().delay(5000); break;
        case 450: can.link().delay(0), hid.link().delay(0), gpio.link().delay(0); break;
        case 500: can.bus_off(), hid.unplug(), gpio.link().set_state(osteon::LinkState::down); break;
        case 550: can.restart(), hid.replug(), gpio.link().set_state(osteon::LinkState::up); break;
        case 600: gpio.glitch(1, t); break;
        default: break;
      }
      got += can.receive(cf) + hid.receive(hr) + gpio.receive(ge);
      (void)can.send(f);
      (void)can.pop_sent(f);
    }
    allocations = Guard::count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(got, 0u);
  EXPECT_GT(can.link().fault_counters().frozen, 0u);
}

TEST(AllocSocketCan, ReceiveOnASocketpairAllocatesNothing) {
  int fds[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0, fds), 0);
  auto t = osteon::SocketCanTransport::adopt(fds[0], {.interface = "pair0"});
  std::array<osteon::CanFrame, 40> out{};
  std::size_t got = 0;
  std::size_t allocations = 0;
  {
    Guard g;
    for (int round = 0; round < 2000; ++round) {
      for (int k = 0; k < 10; ++k) {
        can_frame f{};
        f.can_id = static_cast<canid_t>(k == 9 ? (CAN_ERR_FLAG | CAN_ERR_BUSOFF) : static_cast<unsigned>(k));
        f.len = 8;
        (void)::send(fds[1], &f, sizeof(f), 0);
      }
      const std::uint8_t junk[3] = {1, 2, 3};
      (void)::send(fds[1], junk, sizeof(junk), 0);
      got += t->receive(out);
      (void)t->send(out[0]);
      can_frame back{};
      (void)::recv(fds[1], &back, sizeof(back), MSG_DONTWAIT);
    }
    allocations = Guard::count();
  }
  ::close(fds[1]);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(got, 2000u * 9);
  EXPECT_EQ(t->counters().errors, 2000u * 2);  // the bus-off error frame and the junk datagram
}

TEST(AllocGpio, ReceiveOnEventPipesAllocatesNothing) {
  std::vector<int> reads;
  std::vector<int> writes;
  for (int i = 0; i < 3; ++i) {
    int p[2];
    ASSERT_EQ(::pipe(p), 0);
    reads.push_back(p[0]);
    writes.push_back(p[1]);
  }
  auto t = osteon::GpiodTransport::adopt_event_fds(reads);
  std::array<osteon::GpioEdge, 32> out{};
  std::size_t got = 0;
  std::size_t allocations = 0;
  {
    Guard g;
    for (int round = 0; round < 2000; ++round) {
      for (int k = 0; k < 6; ++k) {
        gpioevent_data e{};
        e.timestamp = static_cast<__u64>(round * 10 + (5 - k));
        e.id = k % 2 == 0 ? GPIOEVENT_EVENT_RISING_EDGE : GPIOEVENT_EVENT_FALLING_EDGE;
        (void)::write(writes[static_cast<std::size_t>(k % 3)], &e, sizeof(e));
      }
      got += t->receive(out);
    }
    allocations = Guard::count();
  }
  for (int fd : writes) ::close(fd);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(got, 2000u * 6);
}

struct FakeHid {
  std::atomic<int> pending{0};
};
int fake_read(void* d, std::uint8_t* buf, std::size_t len) noexcept {
  auto* f = static_cast<FakeHid*>(d);
  if (f->pending.load() == 0) return 0;
  f->pending.fetch_sub(1);
  buf[0] = 1;
  return static_cast<int>(len);
}

TEST(AllocHid, ReceiveWithAnInjectedBackendAllocatesNothing) {
  FakeHid dev;
  osteon::HidBackend b;
  b.open = [&dev](std::string&) -> void* { return &dev; };
  b.read = &fake_read;
  b.close = [](void*) noexcept {};
  auto t = osteon::open_hid({.path = "/dev/fake", .report_bytes = 32}, std::move(b));
  ASSERT_TRUE(t.has_value());
  std::array<osteon::HidReport, 4> out{};
  std::size_t got = 0;
  std::size_t allocations = 0;
  {
    Guard g;
    for (int i = 0; i < 50'000; ++i) {
      dev.pending.store(i % 7);
      got += (*t)->receive(out);
    }
    allocations = Guard::count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(got, 0u);
}

}  // namespace
