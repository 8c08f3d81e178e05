#include <osteon/firmware_bridge/crc8.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>

#include <fmt/format.h>

#include <array>

namespace osteon {
namespace {

constexpr BitField field(std::uint16_t start, std::uint8_t length) noexcept {
  return BitField{start, length, false, false, static_cast<std::uint8_t>((start + length - 1) / 8 + 1)};
}

// The 58-byte payload shared by the FD frame and the HID report: 32 x 12-bit counts (bits
// 0..383), 32 x 2-bit status (bits 384..447), counter (byte 56, low nibble), CRC (byte 57).
void encode_payload(std::span<std::uint8_t> p, std::span<const std::uint16_t> counts, std::span<const std::uint8_t> status,
                    std::uint8_t counter) noexcept {
  const std::size_t n = counts.size() < kRefMaxJoints ? counts.size() : kRefMaxJoints;
  for (std::size_t k = 0; k < n; ++k) {
    insert_bits(p, field(static_cast<std::uint16_t>(12 * k), 12), counts[k] & 0x0FFFu);
    const std::uint8_t s = k < status.size() ? status[k] : 0;
    insert_bits(p, field(static_cast<std::uint16_t>(384 + 2 * k), 2), s & 0x03u);
  }
  p[56] = static_cast<std::uint8_t>(counter & 0x0Fu);
  p[57] = crc8_sae_j1850(p.first(57));
}

// HID descriptor: one input report, id 1, 58 bytes of payload. See docs/protocol.md.
constexpr auto kHidDescriptor = std::to_array<std::uint8_t>({
    0x06, 0x00, 0xFF,  // Usage Page (Vendor Defined 0xFF00)
    0x09, 0x01,        // Usage (0x01: osteon mannequin)
    0xA1, 0x01,        // Collection (Application)
    0x85, 0x01,        //   Report ID (1)
    0x15, 0x00,        //   Logical Minimum (0)
    0x09, 0x02,        //   Usage (0x02: joint positions)
    0x26, 0xFF, 0x0F,  //   Logical Maximum (4095)
    0x75, 0x0C,        //   Report Size (12)
    0x95, 0x20,        //   Report Count (32)
    0x81, 0x02,        //   Input (Data, Variable, Absolute): 48 bytes
    0x09, 0x03,        //   Usage (0x03: joint status)
    0x25, 0x03,        //   Logical Maximum (3)
    0x75, 0x02,        //   Report Size (2)
    0x95, 0x20,        //   Report Count (32)
    0x81, 0x02,        //   Input (Data, Variable, Absolute): 8 bytes
    0x09, 0x04,        //   Usage (0x04: rolling counter)
    0x25, 0x0F,        //   Logical Maximum (15)
    0x75, 0x04,        //   Report Size (4)
    0x95, 0x01,        //   Report Count (1)
    0x81, 0x02,        //   Input (Data, Variable, Absolute)
    0x81, 0x03,        //   Input (Constant): 4 bits of padding
    0x09, 0x05,        //   Usage (0x05: CRC-8)
    0x26, 0xFF, 0x00,  //   Logical Maximum (255)
    0x75, 0x08,        //   Report Size (8)
    0x95, 0x01,        //   Report Count (1)
    0x81, 0x02,        //   Input (Data, Variable, Absolute)
    0xC0,              // End Collection
});

}  // namespace

CanFrame encode_reference_can_group(std::uint8_t group, std::span<const std::uint16_t> counts,
                                    std::span<const std::uint8_t> status, std::uint8_t counter, std::int64_t t_ns) noexcept {
  CanFrame f;
  f.id = kRefCanBaseId + (group & 0x07u);
  f.len = 8;
  f.t_ns = t_ns;
  const std::span<std::uint8_t> d(f.data, 8);
  for (std::size_t k = 0; k < kRefJointsPerGroup; ++k) {
    const std::uint16_t c = k < counts.size() ? counts[k] : 0;
    const std::uint8_t s = k < status.size() ? status[k] : 0;
    insert_bits(d, field(static_cast<std::uint16_t>(12 * k), 12), c & 0x0FFFu);
    insert_bits(d, field(static_cast<std::uint16_t>(48 + k), 1), s != 0 ? 1u : 0u);
  }
  insert_bits(d, field(52, 4), counter & 0x0Fu);
  d[7] = crc8_sae_j1850(d.first(7));
  return f;
}

std::size_t encode_reference_can(std::span<const std::uint16_t> counts, std::span<const std::uint8_t> status,
                                 std::uint8_t counter, std::span<CanFrame> out, std::int64_t t_ns) noexcept {
  const std::size_t n = counts.size() < kRefMaxJoints ? counts.size() : kRefMaxJoints;
  const std::size_t groups = (n + kRefJointsPerGroup - 1) / kRefJointsPerGroup;
  std::size_t written = 0;
  for (std::size_t g = 0; g < groups && written < out.size(); ++g) {
    const std::size_t first = g * kRefJointsPerGroup;
    const std::size_t cnt = (n - first) < kRefJointsPerGroup ? (n - first) : kRefJointsPerGroup;
    const auto st = first < status.size() ? status.subspan(first, (status.size() - first) < cnt ? (status.size() - first) : cnt)
                                          : std::span<const std::uint8_t>{};
    out[written++] = encode_reference_can_group(static_cast<std::uint8_t>(g), counts.subspan(first, cnt), st, counter, t_ns);
  }
  return written;
}

CanFrame encode_reference_canfd(std::span<const std::uint16_t> counts, std::span<const std::uint8_t> status,
                                std::uint8_t counter, std::int64_t t_ns) noexcept {
  CanFrame f;
  f.id = kRefCanFdId;
  f.len = kRefFdLen;
  f.flags = kCanFd | kCanFdBrs;
  f.t_ns = t_ns;
  encode_payload(std::span<std::uint8_t>(f.data, kRefPayloadLen), counts, status, counter);
  return f;
}

HidReport encode_reference_hid(std::span<const std::uint16_t> counts, std::span<const std::uint8_t> status,
                               std::uint8_t counter, std::int64_t t_ns) noexcept {
  HidReport r;
  r.len = kRefHidReportLen;
  r.t_ns = t_ns;
  r.data[0] = kRefHidReportId;
  encode_payload(std::span<std::uint8_t>(r.data + 1, kRefPayloadLen), counts, status, counter);
  return r;
}

std::span<const std::uint8_t> reference_hid_descriptor() noexcept { return kHidDescriptor; }

CanDecoderConfig reference_can_config(std::size_t joints, std::uint16_t first_channel, bool fd) {
  CanDecoderConfig c;
  c.counter_signal = "RollingCounter";
  c.crc_signal = "Crc";
  for (std::size_t k = 0; k < joints && k < kRefMaxJoints; ++k) {
    CanSignalBinding b;
    b.signal = fd ? fmt::format("Fd_Joint{}_Pos", k) : fmt::format("Joint{}_Pos", k);
    b.fault_signal = fd ? fmt::format("Fd_Joint{}_Status", k) : fmt::format("Joint{}_Fault", k);
    b.channel = static_cast<std::uint16_t>(first_channel + k);
    c.bindings.push_back(std::move(b));
  }
  return c;
}

}  // namespace osteon
