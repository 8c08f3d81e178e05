// CiA 406: the mock node only sends PDOs after NMT start; node -> frames -> decoder -> position.
#include <osteon/firmware_bridge/cia406.hpp>
#include <osteon/hil_mocks/cia406_node.hpp>

#include <gtest/gtest.h>

#include <array>

namespace {
using osteon::CanFrame;
using namespace osteon;
using osteon::Reading;
using osteon::MockCia406Config;
using osteon::MockCia406Node;

TEST(CanCia406, NmtStartFrame) {
  const CanFrame f = nmt_start_frame(5);
  EXPECT_EQ(f.id, 0x000u);
  EXPECT_EQ(f.len, 2u);
  EXPECT_EQ(f.data[0], 0x01);
  EXPECT_EQ(f.data[1], 5);
}

TEST(CanCia406, MockNodeToFramesToDecoderToPosition) {
  MockCia406Config nc;
  nc.node_id = 5;
  nc.heartbeat_period_ns = 100'000'000;
  nc.pdo_period_ns = 1'000'000;
  MockCia406Node node(nc);
  node.set_position(123456);  // 0x0001E240
  Cia406Config dc;
  dc.node_id = 5;
  dc.channel = 9;
  dc.heartbeat_timeout_ns = 300'000'000;
  Cia406Decoder dec(dc);
  std::array<CanFrame, 4> frames{};
  std::array<Reading, 4> out{};
  std::size_t readings = 0;
  const auto run = [&](std::int64_t now) {
    const std::size_t n = node.poll(now, frames);
    for (std::size_t i = 0; i < n; ++i) readings += dec.decode(frames[i], std::span(out).subspan(readings % 4, 1));
    return n;
  };
  // Boot-up, then heartbeats only: pre-operational, no PDO.
  ASSERT_EQ(run(0), 1u);
  EXPECT_EQ(frames[0].id, 0x705u);
  EXPECT_EQ(frames[0].data[0], 0x00);
  EXPECT_EQ(dec.nmt_state(), NmtState::bootup);
  for (std::int64_t t = 1'000'000; t <= 200'000'000; t += 1'000'000) run(t);
  EXPECT_EQ(readings, 0u);
  EXPECT_EQ(dec.nmt_state(), NmtState::pre_operational);
  EXPECT_EQ(dec.counters().heartbeats, 3u);  // boot-up, 100 ms, 200 ms
  EXPECT_EQ(dec.last_heartbeat_ns(), 200'000'000);
  // A start for another node changes nothing.
  EXPECT_FALSE(node.receive(nmt_start_frame(6, 200'500'000)));
  EXPECT_TRUE(node.receive(nmt_start_frame(5, 201'000'000)));
  EXPECT_EQ(node.state(), NmtState::operational);
  // The first PDO comes at once; the last heartbeat still said pre-operational: flagged.
  ASSERT_EQ(run(201'000'000), 1u);
  EXPECT_EQ(frames[0].id, 0x185u);
  EXPECT_EQ(frames[0].len, 4u);
  EXPECT_EQ(frames[0].data[0], 0x40);
  EXPECT_EQ(frames[0].data[1], 0xE2);
  EXPECT_EQ(frames[0].data[2], 0x01);
  EXPECT_EQ(frames[0].data[3], 0x00);
  ASSERT_EQ(readings, 1u);
  EXPECT_EQ(out[0].channel, 9);
  EXPECT_EQ(out[0].value, 123456.0);
  EXPECT_EQ(out[0].flags, osteon::kReadingFault);
  // Run to the next heartbeat (operational) and beyond: fresh positions.
  node.set_position(654321);
  for (std::int64_t t = 202'000'000; t <= 300'000'000; t += 1'000'000) run(t);
  EXPECT_EQ(dec.nmt_state(), NmtState::operational);
  EXPECT_TRUE(dec.fresh(300'000'000));
  EXPECT_EQ(dec.last_raw_position(), 654321u);
  EXPECT_EQ(readings, 1u + 99u);  // one PDO per ms from 202 to 300 ms
  EXPECT_EQ(out[(readings - 1) % 4].value, 654321.0);
  EXPECT_EQ(out[(readings - 1) % 4].flags, 0);
  EXPECT_EQ(dec.counters().stale_pdos, 99u);  // 201..299 ms: pre-op heartbeat at 200 ms still the last
  // Stop: no more PDOs; the decoder sees the stopped heartbeat.
  EXPECT_TRUE(node.receive(nmt_command_frame(kNmtStop, 0)));
  for (std::int64_t t = 301'000'000; t <= 400'000'000; t += 1'000'000) run(t);
  EXPECT_EQ(readings, 100u);
  EXPECT_EQ(dec.nmt_state(), NmtState::stopped);
  EXPECT_FALSE(dec.fresh(400'000'000));
}

TEST(CanCia406, ShortPdosAndOtherNodesAreIgnored) {
  Cia406Decoder dec(Cia406Config{.node_id = 3, .channel = 0, .position_bytes = 4, .scale = 0.5, .offset = 1.0, .heartbeat_timeout_ns = 0});
  std::array<Reading, 1> out{};
  CanFrame f;
  f.id = 0x183;
  f.len = 3;
  EXPECT_EQ(dec.decode(f, out), 0u);
  EXPECT_EQ(dec.counters().short_pdos, 1u);
  f.len = 8;
  f.data[0] = 10;
  EXPECT_EQ(dec.decode(f, out), 1u);
  EXPECT_EQ(out[0].value, 6.0);  // 10 * 0.5 + 1
  EXPECT_EQ(out[0].flags, 0);    // heartbeat not checked
  f.id = 0x184;
  EXPECT_EQ(dec.decode(f, out), 0u);
  EXPECT_EQ(dec.counters().other_frames, 1u);
}

}  // namespace
