// HID report map: the shipped map against the reference encoder, hand-made maps (big endian,
// signed, scaled), short and unknown reports, and errors naming file, line, report and field.
#include <osteon/firmware_bridge/hid_map.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>

#include <gtest/gtest.h>

#include <array>

namespace {
using osteon::HidReport;
using namespace osteon;
using osteon::Reading;

const std::string kMapPath = std::string(OSTEON_SOURCE_DIR) + "/firmware_bridge/data/osteon-mannequin-hid.toml";

HidReport report(std::initializer_list<std::uint8_t> bytes, std::int64_t t = 5) {
  HidReport r;
  r.len = static_cast<std::uint16_t>(bytes.size());
  std::size_t i = 0;
  for (auto b : bytes) r.data[i++] = b;
  r.t_ns = t;
  return r;
}

TEST(HidMap, ReferenceMapDecodesTheReferenceReport) {
  auto map = load_hid_map(kMapPath);
  ASSERT_TRUE(map) << map.error().message;
  ASSERT_EQ(map->reports.size(), 1u);
  EXPECT_EQ(map->reports[0].fields.size(), 66u);  // 32 joints, 32 status, counter, crc
  HidDecoder d(std::move(*map));
  std::array<std::uint16_t, 32> counts{};
  std::array<std::uint8_t, 32> status{};
  for (std::size_t k = 0; k < 32; ++k) counts[k] = static_cast<std::uint16_t>(k * 128 + 3);
  status[4] = kJointEncoderFault;
  const HidReport r = encode_reference_hid(counts, status, 7, 42);
  EXPECT_EQ(r.len, 59u);
  EXPECT_EQ(r.data[0], 1u);
  std::array<Reading, 40> out{};
  ASSERT_EQ(d.decode(r, out), 32u);
  for (std::size_t k = 0; k < 32; ++k) {
    EXPECT_EQ(out[k].channel, k);
    EXPECT_EQ(out[k].value, static_cast<double>(k * 128 + 3));
    EXPECT_EQ(out[k].flags, k == 4 ? osteon::kReadingFault : 0);
    EXPECT_EQ(out[k].t_ns, 42);
  }
  // The same report again: the counter did not advance.
  EXPECT_EQ(d.decode(r, out), 0u);
  EXPECT_EQ(d.counters().integrity.repeated, 1u);
  HidReport bad = encode_reference_hid(counts, status, 8);
  bad.data[10] ^= 1;
  EXPECT_EQ(d.decode(bad, out), 0u);
  EXPECT_EQ(d.counters().integrity.corrupted, 1u);
  HidReport shorter = encode_reference_hid(counts, status, 9);
  shorter.len = 58;
  EXPECT_EQ(d.decode(shorter, out), 0u);
  EXPECT_EQ(d.counters().short_reports, 1u);
}

TEST(HidMap, TheDescriptorDescribesTheReportLength) {
  // Sum of report size x count over the Input items = the payload's bits (58 bytes).
  const auto desc = reference_hid_descriptor();
  unsigned size = 0, count = 0, bits = 0;
  for (std::size_t i = 0; i < desc.size();) {
    const std::uint8_t prefix = desc[i];
    const std::size_t n = (prefix & 3u) == 3u ? 4 : (prefix & 3u);
    unsigned v = 0;
    for (std::size_t k = 0; k < n; ++k) v |= static_cast<unsigned>(desc[i + 1 + k]) << (8 * k);
    switch (prefix & 0xFCu) {
      case 0x74: size = v; break;
      case 0x94: count = v; break;
      case 0x80: bits += size * count; break;
      default: break;
    }
    i += 1 + n;
  }
  EXPECT_EQ(bits, 58u * 8u);
  EXPECT_EQ(desc[0], 0x06);
  EXPECT_EQ(desc[2], 0xFF);  // usage page 0xFF00
  EXPECT_EQ(desc.back(), 0xC0);
  EXPECT_EQ(desc.size(), 56u);
}

constexpr const char* kMap = R"(format = "osteon-hid-map/1"
[[reports]]
id = 2
length = 6
  [[reports.fields]]
  name = "big16"
  bit_offset = 8
  bit_size = 16
  byte_order = "big"
  channel = 10
  [[reports.fields]]
  name = "s12"
  bit_offset = 24
  bit_size = 12
  signed = true
  scale = 0.5
  offset = -1.0
  channel = 11
  [[reports.fields]]
  name = "raw4"
  bit_offset = 36
  bit_size = 4
  scale = 100.0
  raw = true
  channel = 12
  fault_field = "flag"
  [[reports.fields]]
  name = "flag"
  bit_offset = 47
  bit_size = 1
[[reports]]
id = 3
length = 2
  [[reports.fields]]
  name = "b"
  bit_offset = 8
  bit_size = 8
  channel = 0
)";

TEST(HidMap, BigEndianSignedScaledAndRawFields) {
  auto map = parse_hid_map(kMap, "map.toml");
  ASSERT_TRUE(map) << map.error().message;
  HidDecoder d(std::move(*map));
  std::array<Reading, 4> out{};
  // Report 2: 12 34 | 0x56 0xF8 -> bits 24..35: 0x856 (byte 3 = 0x56, low nibble of byte 4 = 0x8):
  // signed 12-bit 0x856 = 2134 - 4096 = -1962 -> -1962 * 0.5 - 1 = -982; raw4 = high nibble of
  // byte 4 = 0xF = 15 (raw: scale ignored); flag = bit 7 of byte 5 = 1 -> raw4 faulted.
  ASSERT_EQ(d.decode(report({2, 0x12, 0x34, 0x56, 0xF8, 0x80}), out), 3u);
  EXPECT_EQ(out[0].channel, 10);
  EXPECT_EQ(out[0].value, 0x1234);  // big endian
  EXPECT_EQ(out[1].value, -982.0);
  EXPECT_EQ(out[2].value, 15.0);
  EXPECT_EQ(out[2].flags, osteon::kReadingFault);
  EXPECT_EQ(out[0].flags, 0);
  ASSERT_EQ(d.decode(report({3, 0xAA}), out), 1u);
  EXPECT_EQ(out[0].value, 170.0);
  EXPECT_EQ(d.decode(report({2, 0x12, 0x34, 0x56, 0xF8}), out), 0u);  // 5 < 6 bytes
  EXPECT_EQ(d.decode(report({9, 1, 2, 3, 4, 5, 6}), out), 0u);      // no report 9
  EXPECT_EQ(d.decode(report({}), out), 0u);                          // empty
  HidReport huge = report({3, 0x01});
  huge.len = 1000;  // clamped to the 64-byte buffer
  EXPECT_EQ(d.decode(huge, out), 1u);
  EXPECT_EQ(d.counters().short_reports, 1u);
  EXPECT_EQ(d.counters().unknown_report, 2u);
  EXPECT_EQ(d.counters().decoded, 3u);
}

std::string error_of(const std::string& text) {
  auto r = parse_hid_map(text, "map.toml");
  EXPECT_FALSE(r);
  return r ? std::string() : r.error().message;
}

TEST(HidMap, BadMapsNameFileLineReportAndField) {
  const std::string head = "format = \"osteon-hid-map/1\"\n[[reports]]\nid = 1\nlength = 4\n[[reports.fields]]\nname = \"x\"\n";
  EXPECT_EQ(error_of(head + "bit_offset = 30\nbit_size = 8\n"),
            "map.toml:7: report 1: field 'x': key 'bit_offset': field 'x' (bits 30..37) does not fit in the report's 4 bytes");
  EXPECT_EQ(error_of(head + "bit_offset = 8\nbit_size = 65\n"),
            "map.toml:8: report 1: field 'x': key 'bit_size': 65 is outside 1..64");
  EXPECT_EQ(error_of(head + "bit_offset = 8\nbit_size = 8\nbyte_order = \"middle\"\n"),
            "map.toml:9: report 1: field 'x': key 'byte_order': must be \"little\" or \"big\"");
  EXPECT_EQ(error_of(head + "bit_offset = 9\nbit_size = 8\nbyte_order = \"big\"\n"),
            "map.toml:7: report 1: field 'x': key 'bit_offset': a big-endian field must start on a byte and be whole bytes");
  EXPECT_EQ(error_of(head + "bit_offset = 8\nbit_size = 8\nchanel = 3\n"), "map.toml:9: report 1: field 'x': key 'chanel': unknown key");
  EXPECT_EQ(error_of(head + "bit_size = 8\n"), "map.toml:5: report 1: field 'x': key 'bit_offset': missing");
  EXPECT_EQ(error_of(head + "bit_offset = 8\nbit_size = 8\nfault_field = \"y\"\n"),
            "map.toml:9: report 1: key 'fault_field': no field 'y' in the report");
  EXPECT_EQ(error_of("format = \"osteon-hid-map/2\"\n"), "map.toml:1: report map: key 'format': 'osteon-hid-map/2' is not osteon-hid-map/1");
  EXPECT_EQ(error_of("format = \"osteon-hid-map/1\"\n[[reports]\n").substr(0, 11), "map.toml:2:");
  auto io = load_hid_map("/nonexistent.toml");
  ASSERT_FALSE(io);
  EXPECT_EQ(io.error().kind, osteon::ErrorKind::io);
}

}  // namespace
