// The osteon reference mannequin protocol: CRC-8 test vector, the documented frame test vector,
// encoders -> the shipped DBC -> CanDecoder, and rolling counter / CRC integrity.
#include <osteon/firmware_bridge/crc8.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>

#include <gtest/gtest.h>

#include <array>
#include <string_view>

namespace {
using osteon::CanFrame;
using namespace osteon;
using osteon::Reading;

const std::string kDbcPath = std::string(OSTEON_SOURCE_DIR) + "/firmware_bridge/data/osteon-mannequin.dbc";

CanDecoder reference_decoder(std::size_t joints, bool fd) {
  auto dbc = load_dbc(kDbcPath);
  EXPECT_TRUE(dbc) << dbc.error().message;
  auto d = CanDecoder::create(*dbc, reference_can_config(joints, 0, fd));
  EXPECT_TRUE(d) << d.error().message;
  return std::move(*d);
}

TEST(CanCrc8, SaeJ1850CheckValue) {
  constexpr std::string_view s = "123456789";
  std::array<std::uint8_t, 9> b{};
  for (std::size_t i = 0; i < 9; ++i) b[i] = static_cast<std::uint8_t>(s[i]);
  EXPECT_EQ(crc8_sae_j1850(b), 0x4B);
  static_assert(crc8_sae_j1850(std::span<const std::uint8_t>()) == 0x00);  // 0xFF ^ 0xFF
}

TEST(CanReference, FrameTestVectorOfTheProtocolDocument) {
  // docs/protocol.md: joints 0x123, 0x456, 0x789, 0xABC; joints 1 and 3 faulted; counter 5.
  const std::array<std::uint16_t, 4> counts = {0x123, 0x456, 0x789, 0xABC};
  const std::array<std::uint8_t, 4> status = {0, kJointEncoderFault, 0, kJointMagnetRange};
  const CanFrame f = encode_reference_can_group(0, counts, status, 5);
  EXPECT_EQ(f.id, 0x100u);
  EXPECT_EQ(f.len, 8u);
  const std::array<std::uint8_t, 8> expected = {0x23, 0x61, 0x45, 0x89, 0xC7, 0xAB, 0x5A, 0xDC};
  for (std::size_t i = 0; i < 8; ++i) EXPECT_EQ(f.data[i], expected[i]) << "byte " << i;
}

TEST(CanReference, ClassicFramesDecodeThroughTheShippedDbc) {
  std::array<std::uint16_t, 30> counts{};
  std::array<std::uint8_t, 30> status{};
  for (std::size_t k = 0; k < counts.size(); ++k) counts[k] = static_cast<std::uint16_t>(137 * k + 5);
  status[6] = kJointMagnetRange;
  counts[29] = 0xF123;  // 12 bits on the wire: 0x123
  std::array<CanFrame, 8> frames{};
  ASSERT_EQ(encode_reference_can(counts, status, 3, frames, 1000), 8u);  // ceil(30 / 4)
  EXPECT_EQ(frames[7].id, 0x107u);
  CanDecoder d = reference_decoder(30, false);
  std::array<Reading, 64> out{};
  std::size_t n = 0;
  for (const auto& f : frames) n += d.decode(f, std::span(out).subspan(n));
  ASSERT_EQ(n, 30u);
  for (std::size_t k = 0; k < 30; ++k) {
    EXPECT_EQ(out[k].channel, k);
    EXPECT_EQ(out[k].value, k == 29 ? 0x123 : static_cast<double>(137 * k + 5));
    EXPECT_EQ(out[k].flags, k == 6 ? osteon::kReadingFault : 0) << k;
    EXPECT_EQ(out[k].t_ns, 1000);
  }
  EXPECT_EQ(d.counters().integrity.accepted, 8u);
}

TEST(CanReference, CanFdFrameDecodesThroughTheShippedDbc) {
  std::array<std::uint16_t, 32> counts{};
  std::array<std::uint8_t, 32> status{};
  for (std::size_t k = 0; k < 32; ++k) counts[k] = static_cast<std::uint16_t>(4095 - 100 * k);
  status[31] = kJointEncoderFault | kJointMagnetRange;
  const CanFrame f = encode_reference_canfd(counts, status, 9);
  EXPECT_EQ(f.id, 0x120u);
  EXPECT_EQ(f.len, 64u);
  EXPECT_EQ(f.flags, osteon::kCanFd | osteon::kCanFdBrs);
  EXPECT_EQ(f.data[56], 9);
  EXPECT_EQ(f.data[57], crc8_sae_j1850(std::span(f.data, 57)));
  CanDecoder d = reference_decoder(32, true);
  std::array<Reading, 32> out{};
  ASSERT_EQ(d.decode(f, out), 32u);
  for (std::size_t k = 0; k < 32; ++k) {
    EXPECT_EQ(out[k].value, static_cast<double>(4095 - 100 * k));
    EXPECT_EQ(out[k].flags, k == 31 ? osteon::kReadingFault : 0);
  }
}

TEST(CanIntegrity, RepeatedSkippedAndCorruptedFramesAreDetected) {
  const std::array<std::uint16_t, 4> counts = {1, 2, 3, 4};
  CanDecoder d = reference_decoder(4, false);
  std::array<Reading, 4> out{};
  const auto send = [&](std::uint8_t counter, bool corrupt = false) {
    CanFrame f = encode_reference_can_group(0, counts, {}, counter);
    if (corrupt) f.data[2] ^= 0x10;  // one bit flipped on the way
    return d.decode(f, out);
  };
  EXPECT_EQ(send(14), 4u);   // first frame: accepted
  EXPECT_EQ(send(15), 4u);
  EXPECT_EQ(send(0), 4u);    // wraps 15 -> 0
  EXPECT_EQ(send(0), 0u);    // repeat: dropped
  EXPECT_EQ(send(3), 4u);    // 1 and 2 lost: skipped 2, values used
  EXPECT_EQ(send(4, true), 0u);  // corrupted: dropped, counter state unchanged
  EXPECT_EQ(send(4), 4u);    // so 4 follows 3: no skip
  CanFrame bad_crc = encode_reference_can_group(0, counts, {}, 5);
  bad_crc.data[7] ^= 0xFF;
  EXPECT_EQ(d.decode(bad_crc, out), 0u);
  const auto& c = d.counters().integrity;
  EXPECT_EQ(c.accepted, 5u);
  EXPECT_EQ(c.repeated, 1u);
  EXPECT_EQ(c.skipped, 2u);
  EXPECT_EQ(c.corrupted, 2u);
  EXPECT_EQ(d.counters().decoded, 5u);
}

TEST(CanReference, EncodersHandlePartialGroupsAndSmallOutputs) {
  const std::array<std::uint16_t, 5> counts = {10, 20, 30, 40, 50};
  std::array<CanFrame, 1> one{};
  EXPECT_EQ(encode_reference_can(counts, {}, 0, one), 1u);  // room for one frame only
  std::array<CanFrame, 4> frames{};
  ASSERT_EQ(encode_reference_can(counts, {}, 0, frames), 2u);
  CanDecoder d = reference_decoder(8, false);
  std::array<Reading, 8> out{};
  ASSERT_EQ(d.decode(frames[1], out), 4u);
  EXPECT_EQ(out[0].value, 50.0);  // joint 4
  EXPECT_EQ(out[1].value, 0.0);   // joints 5..7 absent: sent as 0
}

// Reordered frames: a counter step of 1..7 (within half the 4-bit range) is forward, anything
// else an older frame delivered late: dropped, counted as reordered, the stream's state kept;
// three frames outside the window in sequence with each other resync the stream.
TEST(CanReference, ReorderedFramesAreCountedAndNeverUsed) {
  const std::array<std::uint16_t, 4> counts = {100, 200, 300, 400};
  CanDecoder d = reference_decoder(4, false);
  std::array<Reading, 4> out{};
  const auto send = [&](std::uint8_t counter) { return d.decode(encode_reference_can_group(0, counts, {}, counter), out); };
  EXPECT_EQ(send(5), 4u);
  EXPECT_EQ(send(6), 4u);
  EXPECT_EQ(send(8), 4u);   // 7 lost (so far): skipped 1
  EXPECT_EQ(send(7), 0u);   // ...then it arrives late: an older frame, not used
  EXPECT_EQ(send(6), 0u);   // an even older one
  EXPECT_EQ(send(9), 4u);   // the stream goes on from 8: no skip
  EXPECT_EQ(send(0), 4u);   // 9 + 7 (mod 16): the largest forward step, 6 skipped
  EXPECT_EQ(send(8), 0u);   // 0 + 8: half the range is not forward
  EXPECT_EQ(send(1), 4u);
  // 8 frames lost: 10 is outside the window; three such frames in sequence resync the stream.
  EXPECT_EQ(send(10), 0u);
  EXPECT_EQ(send(11), 0u);
  EXPECT_EQ(send(12), 4u);  // the new start
  EXPECT_EQ(send(13), 4u);
  const auto& c = d.counters().integrity;
  EXPECT_EQ(c.accepted, 8u);
  EXPECT_EQ(c.reordered, 5u);
  EXPECT_EQ(c.resyncs, 1u);
  EXPECT_EQ(c.skipped, 7u);
  EXPECT_EQ(c.repeated, 0u);
  EXPECT_EQ(d.counters().decoded, 8u);
  // The same rule on its own (HID streams use it too).
  RollingCounter rc;
  IntegrityCounters ic;
  EXPECT_EQ(rc.check(3, true, ic), FrameVerdict::accepted);
  EXPECT_EQ(rc.check(2, true, ic), FrameVerdict::reordered);
  EXPECT_EQ(rc.last(), 3u);
  EXPECT_EQ(rc.check(3, true, ic), FrameVerdict::repeated);
  EXPECT_EQ(rc.check(10, true, ic), FrameVerdict::accepted);
  EXPECT_EQ(ic.reordered, 1u);
}

}  // namespace
