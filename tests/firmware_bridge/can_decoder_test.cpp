// CanDecoder: worked examples (expected values by hand, in the comments) cross-checked against
// an independent bit-by-bit reference, multiplexing, range faults, unknown ids, short frames.
#include <osteon/firmware_bridge/can_decoder.hpp>

#include <gtest/gtest.h>

#include <array>
#include <random>

namespace {

using osteon::CanFrame;
using osteon::Reading;
using osteon::CanDecoder;
using osteon::CanDecoderConfig;

// Independent reference: one bit at a time, straight from the DBC definition.
// Intel: bit i of the value is frame bit (start + i). Motorola: the value's MSB is frame bit
// `start`; each next bit is one lower in the byte, or bit 7 of the next byte after bit 0.
std::uint64_t reference_bits(const std::uint8_t* d, unsigned start, unsigned len, bool motorola) {
  const auto bit = [&](unsigned p) -> std::uint64_t { return (static_cast<unsigned>(d[p / 8]) >> (p % 8)) & 1u; };
  std::uint64_t v = 0;
  if (!motorola) {
    for (unsigned i = 0; i < len; ++i) v |= bit(start + i) << i;
  } else {
    unsigned p = start;
    for (unsigned i = 0; i < len; ++i) {
      v = (v << 1) | bit(p);
      p = (p % 8 == 0) ? p + 15 : p - 1;
    }
  }
  return v;
}
double reference_value(const std::uint8_t* d, unsigned start, unsigned len, bool motorola, bool is_signed) {
  std::uint64_t v = reference_bits(d, start, len, motorola);
  // Sign extension in unsigned arithmetic (no signed overflow), then the two's-complement value.
  if (is_signed && len < 64 && ((v >> (len - 1)) & 1u))
    return static_cast<double>(static_cast<std::int64_t>(v | ~((std::uint64_t{1} << len) - 1u)));
  return is_signed ? static_cast<double>(static_cast<std::int64_t>(v)) : static_cast<double>(v);
}

// Data 12 34 56 78 9A BC DE F0 (byte 0 first).
constexpr const char* kDbc = R"(BU_: Ecu
BO_ 291 Test: 8 Ecu
 SG_ IntelU12 : 4|12@1+ (1,0) [0|0] "" Vector__XXX
 SG_ IntelS16 : 40|16@1- (0.5,10) [0|0] "" Vector__XXX
 SG_ Intel20 : 20|20@1+ (1,0) [0|0] "" Vector__XXX
 SG_ MotoU12 : 7|12@0+ (1,0) [0|0] "" Vector__XXX
 SG_ MotoS16 : 39|16@0- (0.01,-5) [0|0] "" Vector__XXX
 SG_ Moto10 : 11|10@0+ (1,0) [0|0] "" Vector__XXX
 SG_ Intel64 : 0|64@1+ (1,0) [0|0] "" Vector__XXX
 SG_ Flag : 63|1@1+ (1,0) [0|0] "" Vector__XXX
BO_ 2147484000 MuxMsg: 4 Ecu
 SG_ Sel M : 0|8@1+ (1,0) [0|0] "" Vector__XXX
 SG_ A m0 : 8|16@1+ (1,0) [0|0] "" Vector__XXX
 SG_ B m1 : 8|16@1- (1,0) [0|0] "" Vector__XXX
 SG_ Range : 24|8@1+ (2,0) [10|40] "" Vector__XXX
BO_ 100 Short: 2 Ecu
 SG_ Q : 0|16@1+ (1,0) [0|0] "" Vector__XXX
)";

CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes, std::int64_t t = 7) {
  CanFrame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (auto b : bytes) f.data[i++] = b;
  f.t_ns = t;
  return f;
}

CanDecoder make(const CanDecoderConfig& cfg) {
  auto dbc = osteon::parse_dbc(kDbc, "test.dbc");
  EXPECT_TRUE(dbc) << dbc.error().message;
  auto d = CanDecoder::create(*dbc, cfg);
  EXPECT_TRUE(d) << d.error().message;
  return std::move(*d);
}

TEST(CanDecoder, IntelAndMotorolaWorkedExamples) {
  CanDecoderConfig cfg;
  const char* names[] = {"IntelU12", "IntelS16", "Intel20", "MotoU12", "MotoS16", "Moto10", "Intel64", "Test.Flag"};
  for (std::uint16_t i = 0; i < 8; ++i) cfg.bindings.push_back({names[i], i, false, ""});
  cfg.bindings.push_back({"IntelS16", 20, true, ""});  // the same signal, raw
  CanDecoder d = make(cfg);
  const CanFrame f = frame(291, {0x12, 0x34, 0x56, 0x78, 0x9A, 0xBC, 0xDE, 0xF0});
  std::array<Reading, 16> out{};
  ASSERT_EQ(d.decode(f, out), 9u);
  // IntelU12, bits 4..15: high nibble of byte 0 (0x1), then byte 1 (0x34) above it: 0x341 = 833.
  EXPECT_EQ(out[0].value, 833.0);
  // IntelS16, bytes 5..6 little endian: 0xDEBC = 57020 -> signed 57020 - 65536 = -8516;
  // physical -8516 * 0.5 + 10 = -4248.
  EXPECT_EQ(out[1].value, -4248.0);
  EXPECT_EQ(out[8].value, -8516.0);
  EXPECT_EQ(out[8].channel, 20);
  // Intel20, bits 20..39: byte 2's high nibble 0x5, byte 3 0x78, byte 4 0x9A: 0x9A785 = 632709.
  EXPECT_EQ(out[2].value, 632709.0);
  // MotoU12, MSB at bit 7 of byte 0: all of byte 0 (0x12), then byte 1's top nibble (0x3): 0x123 = 291.
  EXPECT_EQ(out[3].value, 291.0);
  // MotoS16, MSB at bit 7 of byte 4: bytes 4, 5 big endian: 0x9ABC = 39612 -> -25924;
  // physical -25924 * 0.01 - 5 = -264.24.
  EXPECT_DOUBLE_EQ(out[4].value, -264.24);
  // Moto10, MSB at bit 3 of byte 1: byte 1's low 4 bits (0x4 = 0100), then byte 2's top 6 bits
  // (0x56 = 010101|10 -> 010101 = 0x15): (0x4 << 6) | 0x15 = 277.
  EXPECT_EQ(out[5].value, 277.0);
  // Intel64: the whole frame little endian, 0xF0DEBC9A78563412.
  EXPECT_EQ(out[6].value, static_cast<double>(0xF0DEBC9A78563412ull));
  // Flag: bit 63 = the MSB of byte 7 (0xF0): 1.
  EXPECT_EQ(out[7].value, 1.0);
  for (std::size_t i = 0; i < 9; ++i) {
    EXPECT_EQ(out[i].t_ns, 7);
    EXPECT_EQ(out[i].flags, 0);
  }
  // Cross-check with the bit-by-bit reference.
  EXPECT_EQ(out[0].value, reference_value(f.data, 4, 12, false, false));
  EXPECT_EQ(out[8].value, reference_value(f.data, 40, 16, false, true));
  EXPECT_EQ(out[2].value, reference_value(f.data, 20, 20, false, false));
  EXPECT_EQ(out[3].value, reference_value(f.data, 7, 12, true, false));
  EXPECT_DOUBLE_EQ(out[4].value, reference_value(f.data, 39, 16, true, true) * 0.01 - 5);
  EXPECT_EQ(out[5].value, reference_value(f.data, 11, 10, true, false));
  EXPECT_EQ(d.counters().decoded, 1u);
}

TEST(CanDecoder, ExtractionAgreesWithTheBitByBitReferenceEverywhere) {
  std::mt19937_64 rng(42);
  std::uint8_t data[64];
  int checked = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    const auto len = static_cast<unsigned>(1 + rng() % 64);
    const auto start = static_cast<unsigned>(rng() % 512);
    const bool moto = (rng() & 1) != 0;
    const bool sgn = (rng() & 1) != 0;
    auto f = osteon::make_bit_field(start, len, moto, sgn);
    if (!f) continue;
    ++checked;
    ASSERT_EQ(osteon::extract_bits(data, *f), reference_bits(data, start, len, moto)) << start << " " << len << " " << moto;
    ASSERT_EQ(osteon::field_value(osteon::extract_bits(data, *f), *f), reference_value(data, start, len, moto, sgn));
    // insert_bits is the inverse: write a value into zeros, read it back bit by bit.
    std::uint8_t z[64] = {};
    const std::uint64_t v = rng() & (len == 64 ? ~0ull : ((1ull << len) - 1));
    osteon::insert_bits(z, *f, v);
    ASSERT_EQ(reference_bits(z, start, len, moto), v);
  }
  EXPECT_GT(checked, 15000);
}

TEST(CanDecoder, MultiplexedSignalsOnlyWhenTheMultiplexorMatches) {
  CanDecoderConfig cfg;
  cfg.bindings = {{"A", 1, false, ""}, {"B", 2, false, ""}, {"Range", 3, false, ""}};
  CanDecoder d = make(cfg);
  std::array<Reading, 4> out{};
  // Extended id 0x160 (Linux EFF flag, the DBC's bit 31): Sel 0 -> A = 0x1234 = 4660; Range 15 * 2 = 30.
  ASSERT_EQ(d.decode(frame(0x80000160u, {0, 0x34, 0x12, 15}), out), 2u);
  EXPECT_EQ(out[0].channel, 1);
  EXPECT_EQ(out[0].value, 4660.0);
  EXPECT_EQ(out[1].value, 30.0);
  EXPECT_EQ(out[1].flags, 0);
  // Sel 1 -> B = 0xFFFE signed = -2; Range 25 * 2 = 50 > 40: faulted.
  ASSERT_EQ(d.decode(frame(0x80000160u, {1, 0xFE, 0xFF, 25}), out), 2u);
  EXPECT_EQ(out[0].channel, 2);
  EXPECT_EQ(out[0].value, -2.0);
  EXPECT_EQ(out[1].value, 50.0);
  EXPECT_EQ(out[1].flags, osteon::kReadingFault);
  // Sel 7: neither A nor B.
  ASSERT_EQ(d.decode(frame(0x80000160u, {7, 0, 0, 10}), out), 1u);
  EXPECT_EQ(out[0].channel, 3);
  EXPECT_EQ(d.counters().out_of_range, 1u);
  // The same id as an 11-bit frame is another message: unknown.
  EXPECT_EQ(d.decode(frame(0x160, {0, 0, 0, 0}), out), 0u);
  EXPECT_EQ(d.counters().unknown_id, 1u);
}

TEST(CanDecoder, UnknownIdsShortFramesAndRemoteFramesAreCountedAndIgnored) {
  CanDecoderConfig cfg;
  cfg.bindings = {{"Q", 0, false, ""}, {"MotoU12", 1, false, ""}};
  CanDecoder d = make(cfg);
  std::array<Reading, 4> out{};
  EXPECT_EQ(d.decode(frame(0x7FF, {1, 2}), out), 0u);
  EXPECT_EQ(d.decode(frame(0x80001234u, {1, 2}), out), 0u);
  EXPECT_EQ(d.decode(frame(100, {1}), out), 0u);         // needs 2 bytes
  EXPECT_EQ(d.decode(frame(291, {1, 2, 3, 4, 5, 6, 7}), out), 0u);  // needs 8 (Intel64, Flag)
  EXPECT_EQ(d.decode(frame(100 | osteon::kCanRtrFlag, {}), out), 0u);
  CanFrame lying = frame(100, {0x01, 0x02});
  lying.len = 200;  // a length beyond the buffer is clamped to 64, never read past it
  EXPECT_EQ(d.decode(lying, out), 1u);
  EXPECT_EQ(out[0].value, 0x0201);
  EXPECT_EQ(d.decode(frame(100, {0x34, 0x12}), std::span<Reading>()), 0u);  // no room
  const auto& c = d.counters();
  EXPECT_EQ(c.frames, 7u);
  EXPECT_EQ(c.unknown_id, 2u);
  EXPECT_EQ(c.short_frames, 2u);
  EXPECT_EQ(c.not_data, 1u);
  EXPECT_EQ(c.decoded, 2u);
  EXPECT_EQ(c.output_full, 1u);
}

TEST(CanDecoder, BindingErrorsNameTheSignal) {
  auto dbc = osteon::parse_dbc(std::string(kDbc) + "BO_ 101 Dup: 2 Ecu\n SG_ Q : 0|16@1+ (1,0) [0|0] \"\" Vector__XXX\n", "test.dbc");
  ASSERT_TRUE(dbc) << dbc.error().message;
  CanDecoderConfig cfg;
  cfg.bindings = {{"Nope", 0, false, ""}};
  EXPECT_EQ(CanDecoder::create(*dbc, cfg).error().message, "test.dbc: binding 'Nope': no such signal");
  cfg.bindings = {{"Q", 0, false, ""}};
  EXPECT_EQ(CanDecoder::create(*dbc, cfg).error().message,
            "test.dbc: binding 'Q': ambiguous, in messages 'Short' and 'Dup' (write MESSAGE.SIGNAL)");
  cfg.bindings = {{"Dup.Q", 0, false, "Zz"}};
  EXPECT_EQ(CanDecoder::create(*dbc, cfg).error().message, "test.dbc: binding 'Dup.Q': fault signal 'Zz' is not in message 'Dup'");
  cfg.bindings = {{"Dup.Q", 0, false, ""}};
  EXPECT_TRUE(CanDecoder::create(*dbc, cfg));
}

}  // namespace
