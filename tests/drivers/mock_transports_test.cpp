// The in-process mock transports: order, capacity, every fault kind, state changes, and the
// SPSC ring under a real producer thread.
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <osteon/hil_mocks/mock_transports.hpp>
#include <thread>

namespace {

using osteon::CanFrame;
using osteon::GpioEdge;
using osteon::HidReport;
using osteon::LinkState;

CanFrame frame(std::uint32_t id, std::int64_t t, std::uint8_t value = 0) {
  CanFrame f;
  f.id = id;
  f.len = 2;
  f.data[0] = value;
  f.t_ns = t;
  return f;
}

TEST(MockCanBus, DeliversInOrderAndCountsOverflowAsDropped) {
  osteon::MockCanBus bus(8);
  EXPECT_EQ(bus.link().capacity(), 8u);
  for (std::uint32_t i = 0; i < 10; ++i) EXPECT_EQ(bus.push(frame(i, i)), i < 8);
  std::array<CanFrame, 16> out{};
  ASSERT_EQ(bus.receive(out), 8u);
  for (std::uint32_t i = 0; i < 8; ++i) EXPECT_EQ(out[i].id, i);
  EXPECT_EQ(bus.counters().received, 8u);
  EXPECT_EQ(bus.counters().dropped, 2u);
  EXPECT_EQ(bus.link().fault_counters().overflowed, 2u);
  EXPECT_EQ(bus.receive(out), 0u);
}

TEST(MockCanBus, DropAndDuplicateAreObservableAndCounted) {
  osteon::MockCanBus bus(16);
  for (std::uint32_t i = 0; i < 6; ++i) bus.push(frame(i, i));
  bus.link().drop_next(2);
  std::array<CanFrame, 16> out{};
  ASSERT_EQ(bus.receive(std::span(out).first(1)), 1u);
  EXPECT_EQ(out[0].id, 2u);  // 0 and 1 were dropped
  bus.link().duplicate_next(1);
  ASSERT_EQ(bus.receive(std::span(out).first(1)), 1u);  // 3, and its duplicate waits for room
  EXPECT_EQ(out[0].id, 3u);
  ASSERT_EQ(bus.receive(out), 3u);
  EXPECT_EQ(out[0].id, 3u);
  EXPECT_EQ(out[1].id, 4u);
  EXPECT_EQ(out[2].id, 5u);
  const auto f = bus.link().fault_counters();
  EXPECT_EQ(f.dropped, 2u);
  EXPECT_EQ(f.duplicated, 1u);
  EXPECT_EQ(bus.counters().dropped, 2u);
  EXPECT_EQ(bus.counters().received, 5u);
}

TEST(MockCanBus, CorruptFlipsExactlyOneBit) {
  osteon::MockCanBus bus(4);
  bus.push(frame(1, 0, 0b0000'0000));
  bus.link().corrupt_next(1, 3);
  std::array<CanFrame, 4> out{};
  ASSERT_EQ(bus.receive(out), 1u);
  EXPECT_EQ(out[0].data[0], 0b0000'1000);
  EXPECT_EQ(out[0].id, 1u);
  CanFrame empty = frame(0x10, 0);
  empty.len = 0;
  bus.push(empty);
  bus.link().corrupt_next(1, 2);
  ASSERT_EQ(bus.receive(out), 1u);
  EXPECT_EQ(out[0].id, 0x14u);  // an empty frame gets an id bit flipped
  EXPECT_EQ(bus.link().fault_counters().corrupted, 2u);
}

TEST(MockCanBus, DelayHoldsFramesUntilTheirTimeAndKeepsOrder) {
  osteon::MockCanBus bus(8);
  bus.link().set_now(1'000);
  bus.link().delay(500);
  bus.push(frame(1, 900));
  bus.push(frame(2, 950));
  std::array<CanFrame, 4> out{};
  EXPECT_EQ(bus.receive(out), 0u);
  EXPECT_EQ(bus.receive(out), 0u);
  bus.link().set_now(1'420);
  ASSERT_EQ(bus.receive(out), 1u);
  EXPECT_EQ(out[0].id, 1u);
  EXPECT_EQ(out[0].t_ns, 1'400);  // arrival time
  bus.link().set_now(1'450);
  ASSERT_EQ(bus.receive(out), 1u);
  EXPECT_EQ(out[0].id, 2u);
  EXPECT_EQ(bus.link().fault_counters().delayed, 2u);  // each frame counted once, however long held
}

TEST(MockCanBus, FreezeRepeatsTheLastValueWithNewTimestamps) {
  osteon::MockCanBus bus(8);
  bus.push(frame(7, 10, 42));
  std::array<CanFrame, 4> out{};
  ASSERT_EQ(bus.receive(out), 1u);
  bus.link().freeze(true);
  bus.push(frame(8, 20, 43));
  bus.push(frame(9, 30, 44));
  ASSERT_EQ(bus.receive(out), 2u);
  EXPECT_EQ(out[0].id, 7u);
  EXPECT_EQ(out[0].data[0], 42);
  EXPECT_EQ(out[0].t_ns, 20);
  EXPECT_EQ(out[1].data[0], 42);
  EXPECT_EQ(out[1].t_ns, 30);
  EXPECT_EQ(bus.link().fault_counters().frozen, 2u);
  bus.link().freeze(false);
  bus.push(frame(10, 40, 45));
  ASSERT_EQ(bus.receive(out), 1u);
  EXPECT_EQ(out[0].data[0], 45);
}

TEST(MockCanBus, BusOffAndInterfaceDownLoseFramesAndRecoveryCountsAReconnect) {
  osteon::MockCanBus bus(8);
  bus.push(frame(1, 1));
  bus.bus_off();
  EXPECT_EQ(bus.state(), LinkState::bus_off);
  EXPECT_FALSE(bus.push(frame(2, 2)));
  EXPECT_FALSE(bus.send(frame(3, 3)));
  std::array<CanFrame, 4> out{};
  EXPECT_EQ(bus.receive(out), 0u);  // the queued frame is lost too
  EXPECT_EQ(bus.link().fault_counters().lost_while_down, 2u);
  EXPECT_EQ(bus.counters().errors, 1u);
  bus.restart();
  EXPECT_EQ(bus.state(), LinkState::up);
  EXPECT_EQ(bus.counters().reconnects, 1u);
  bus.interface_down();
  EXPECT_EQ(bus.state(), LinkState::down);
  bus.interface_up();
  EXPECT_EQ(bus.counters().reconnects, 2u);
  bus.link().set_state(LinkState::error_passive);  // still receives
  EXPECT_TRUE(bus.push(frame(4, 4)));
  EXPECT_EQ(bus.receive(out), 1u);
  EXPECT_EQ(bus.link().fault_counters().state_changes, 5u);
}

TEST(MockCanBus, SentFramesReachTheMannequin) {
  osteon::MockCanBus bus(4);
  ASSERT_TRUE(bus.send(frame(0x55, 0)));
  CanFrame oversized = frame(1, 0);
  oversized.len = 9;
  EXPECT_FALSE(bus.send(oversized));
  CanFrame got;
  ASSERT_TRUE(bus.pop_sent(got));
  EXPECT_EQ(got.id, 0x55u);
  EXPECT_FALSE(bus.pop_sent(got));
}

TEST(MockCanBusStress, ProducerThreadAndConsumerSeeEveryFrameInOrder) {
  constexpr std::uint32_t kFrames = 500'000;
  osteon::MockCanBus bus(64);
  std::thread producer([&] {
    for (std::uint32_t i = 0; i < kFrames; ++i) {
      CanFrame f = frame(i & 0x7ff, i);
      std::memcpy(f.data, &i, sizeof(i));
      while (!bus.push(f)) std::this_thread::yield();  // full: retry (counted as dropped)
    }
  });
  std::array<CanFrame, 16> out{};
  std::uint32_t expected = 0;
  bool ordered = true;
  while (expected < kFrames) {
    const std::size_t n = bus.receive(out);
    for (std::size_t k = 0; k < n; ++k) {
      std::uint32_t seq = 0;
      std::memcpy(&seq, out[k].data, sizeof(seq));
      ordered = ordered && seq == expected && out[k].t_ns == expected;
      ++expected;
    }
    if (n == 0) std::this_thread::yield();
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(bus.counters().received, kFrames);
  EXPECT_EQ(bus.counters().dropped, bus.link().fault_counters().overflowed);  // refused pushes only
  EXPECT_EQ(bus.receive(out), 0u);
}

TEST(MockHidDevice, UnplugReplugFreezeAndCorrupt) {
  osteon::MockHidDevice dev(8);
  HidReport r;
  r.len = 4;
  r.data[1] = 10;
  r.t_ns = 1;
  ASSERT_TRUE(dev.push(r));
  std::array<HidReport, 4> out{};
  ASSERT_EQ(dev.receive(out), 1u);
  dev.unplug();
  EXPECT_EQ(dev.state(), LinkState::down);
  EXPECT_FALSE(dev.push(r));
  EXPECT_EQ(dev.receive(out), 0u);
  dev.replug();
  EXPECT_EQ(dev.state(), LinkState::up);
  EXPECT_EQ(dev.counters().reconnects, 1u);
  dev.link().freeze(true);
  r.data[1] = 11;
  r.t_ns = 2;
  dev.push(r);
  ASSERT_EQ(dev.receive(out), 1u);
  EXPECT_EQ(out[0].data[1], 10);
  EXPECT_EQ(out[0].t_ns, 2);
  dev.link().freeze(false);
  dev.link().corrupt_next(1, 8 * 4 + 1);  // bit 33 of a 4-byte report: wraps to byte 0, bit 1
  dev.push(r);
  ASSERT_EQ(dev.receive(out), 1u);
  EXPECT_EQ(out[0].data[0], 2);
  EXPECT_EQ(dev.link().fault_counters().corrupted, 1u);
  EXPECT_EQ(dev.link().fault_counters().frozen, 1u);
  EXPECT_EQ(dev.link().fault_counters().lost_while_down, 1u);
}

TEST(MockGpioLines, LevelsMakeEdgesGlitchesAddPairsFreezeSwallows) {
  osteon::MockGpioLines gpio(2, 16);
  EXPECT_TRUE(gpio.set_level(0, true, 100));
  EXPECT_TRUE(gpio.set_level(0, true, 150));  // no change, no edge
  EXPECT_TRUE(gpio.set_level(1, true, 200));
  EXPECT_FALSE(gpio.set_level(2, true, 250));  // no such line
  EXPECT_TRUE(gpio.glitch(0, 300, 10));
  std::array<GpioEdge, 8> out{};
  ASSERT_EQ(gpio.receive(out), 4u);
  EXPECT_EQ(out[0].line, 0);
  EXPECT_EQ(out[0].rising, 1);
  EXPECT_EQ(out[1].line, 1);
  EXPECT_EQ(out[2].rising, 0);  // the glitch: away from high...
  EXPECT_EQ(out[2].t_ns, 300);
  EXPECT_EQ(out[3].rising, 1);  // ...and back
  EXPECT_EQ(out[3].t_ns, 310);
  EXPECT_EQ(gpio.link().fault_counters().glitches, 1u);
  gpio.link().freeze(true);
  gpio.set_level(0, false, 400);
  EXPECT_EQ(gpio.receive(out), 0u);
  EXPECT_EQ(gpio.link().fault_counters().frozen, 1u);
  gpio.link().freeze(false);
  gpio.link().corrupt_next(1);
  gpio.set_level(0, true, 500);
  ASSERT_EQ(gpio.receive(out), 1u);
  EXPECT_EQ(out[0].rising, 0);  // direction flipped
  gpio.link().set_state(LinkState::closed);
  gpio.set_level(1, false, 600);
  EXPECT_EQ(gpio.receive(out), 0u);
  EXPECT_EQ(gpio.state(), LinkState::closed);
}

}  // namespace
