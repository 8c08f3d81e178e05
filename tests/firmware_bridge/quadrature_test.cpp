// x4 quadrature: a known edge sequence with glitches, a lost edge, an index pulse and a
// simultaneous (illegal) change, with exact counts; the velocity from edge timestamps.
#include <osteon/firmware_bridge/quadrature.hpp>

#include <gtest/gtest.h>

#include <array>

namespace {

using osteon::GpioEdge;
using osteon::QuadratureConfig;
using osteon::QuadratureDecoder;

constexpr std::uint16_t A = 3, B = 5, Z = 7;  // configurable lines, not 0/1/2
GpioEdge e(std::uint16_t line, bool rising, std::int64_t t) { return GpioEdge{line, static_cast<std::uint8_t>(rising), t}; }

QuadratureConfig config() {
  QuadratureConfig c;
  c.line_a = A;
  c.line_b = B;
  c.line_z = Z;
  c.channel = 4;
  c.velocity_channel = 5;
  return c;
}

TEST(Quadrature, TheStateTableIsTheGrayCode) {
  using osteon::kQuadTable;
  // Forward: 00 -> 01 -> 11 -> 10 -> 00 (state = B << 1 | A).
  const int fwd[4] = {0, 1, 3, 2};
  for (int i = 0; i < 4; ++i) {
    const int s = fwd[i], n = fwd[(i + 1) % 4];
    EXPECT_EQ(kQuadTable[static_cast<std::size_t>(s << 2 | n)], 1);
    EXPECT_EQ(kQuadTable[static_cast<std::size_t>(n << 2 | s)], -1);
    EXPECT_EQ(kQuadTable[static_cast<std::size_t>(s << 2 | s)], 0);
    EXPECT_EQ(kQuadTable[static_cast<std::size_t>(s << 2 | (s ^ 3))], osteon::kQuadIllegal);
  }
}

TEST(Quadrature, KnownSequenceWithGlitchesIndexAndAnIllegalJump) {
  QuadratureDecoder q(config());
  std::int64_t t = 0;
  const auto feed = [&](std::uint16_t line, bool rising) { q.on_edge(e(line, rising, t += 1000)); };
  // Two full forward cycles: 8 counts.
  for (int cycle = 0; cycle < 2; ++cycle) {
    feed(A, true);
    feed(B, true);
    feed(A, false);
    feed(B, false);
  }
  EXPECT_EQ(q.count(), 8);
  EXPECT_EQ(q.state(), 0);
  // A glitch on A (up and straight back down): +1 - 1.
  feed(A, true);
  feed(A, false);
  EXPECT_EQ(q.count(), 8);
  // A falling edge while A is already low (its rising edge was lost): missed, nothing moves.
  feed(A, false);
  EXPECT_EQ(q.count(), 8);
  // Index pulse: latches 8 and homes.
  feed(Z, true);
  feed(Z, false);
  EXPECT_TRUE(q.homed());
  EXPECT_EQ(q.index_count(), 8);
  EXPECT_EQ(q.index_t_ns(), 12000);
  EXPECT_EQ(q.position(), 0);
  // Three steps backward: 00 -> 10 -> 11 -> 01.
  feed(B, true);
  feed(A, true);
  feed(B, false);
  EXPECT_EQ(q.count(), 5);
  EXPECT_EQ(q.position(), -3);
  // A and B change at the same instant (01 -> 10): a two-step jump, illegal; the count stays.
  q.on_edge(e(A, false, 20000));
  q.on_edge(e(B, true, 20000));
  EXPECT_EQ(q.count(), 5);
  EXPECT_EQ(q.state(), 2);
  // Then forward again from 10: B falls -> 00, +1.
  q.on_edge(e(B, false, 21000));
  EXPECT_EQ(q.count(), 6);
  EXPECT_EQ(q.position(), -2);
  const auto& c = q.counters();
  EXPECT_EQ(c.edges, 19u);
  EXPECT_EQ(c.counted, 14u);  // 8 + 2 (glitch) + 3 + 1; the undone half of the jump not counted
  EXPECT_EQ(c.illegal, 1u);
  EXPECT_EQ(c.missed_edges, 1u);
  EXPECT_EQ(c.index_pulses, 1u);
  // Readings: position on channel 4 (counts from home), faulted (an illegal jump since last read).
  std::array<osteon::Reading, 2> out{};
  ASSERT_EQ(q.readings(out, 21000), 2u);
  EXPECT_EQ(out[0].channel, 4);
  EXPECT_EQ(out[0].value, -2.0);
  EXPECT_EQ(out[0].flags, osteon::kReadingFault);
  EXPECT_EQ(out[1].channel, 5);
  ASSERT_EQ(q.readings(out, 21000), 2u);
  EXPECT_EQ(out[0].flags, 0);  // nothing new since
  // Other lines are ignored.
  q.on_edge(e(9, true, 22000));
  EXPECT_EQ(q.counters().other_lines, 1u);
  EXPECT_EQ(q.count(), 6);
}

TEST(Quadrature, ReverseSwapsTheDirection) {
  QuadratureConfig c = config();
  c.reverse = true;
  QuadratureDecoder q(c, true, false);  // starts at A high: state 01
  q.on_edge(e(B, true, 1));             // 01 -> 11: forward, counted down
  EXPECT_EQ(q.count(), -1);
}

TEST(Quadrature, VelocityFromEdgeTimestamps) {
  QuadratureDecoder q(config());
  const bool a_seq[4] = {true, true, false, false};
  const std::uint16_t lines[4] = {A, B, A, B};
  for (int i = 0; i < 10; ++i) q.on_edge(e(lines[i % 4], a_seq[i % 4], (i + 1) * 1'000'000));  // 1 edge / ms
  EXPECT_EQ(q.count(), 10);
  EXPECT_DOUBLE_EQ(q.velocity(10'000'000), 1000.0);  // 4 counts over the last 4 ms
  EXPECT_DOUBLE_EQ(q.velocity(10'500'000), 1000.0);  // the next edge is not overdue yet
  EXPECT_DOUBLE_EQ(q.velocity(12'000'000), 500.0);   // overdue: at most 1 count per 2 ms
  EXPECT_EQ(q.velocity(10'000'000 + 200'000'000), 0.0);  // timeout
  // Reversal: the velocity only spans edges of the new direction.
  q.on_edge(e(B, false, 11'000'000));  // state was 11 after 10 edges? 10 edges = 2.5 cycles: state 11 -> B falls -> 01: backward
  EXPECT_EQ(q.count(), 9);
  EXPECT_EQ(q.velocity(11'000'000), 0.0);  // one edge of the new direction: no interval yet
  q.on_edge(e(A, false, 11'500'000));      // 01 -> 00: backward
  EXPECT_DOUBLE_EQ(q.velocity(11'500'000), -2000.0);
}

}  // namespace
