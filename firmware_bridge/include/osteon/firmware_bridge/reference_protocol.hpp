#pragma once
// The osteon reference mannequin protocol (docs/protocol.md): what a mannequin firmware sends,
// and encoders that produce its exact bytes (for mock mannequins and firmware test vectors).
// Decoding goes through the generic decoders: CanDecoder with data/osteon-mannequin.dbc and
// reference_can_config(), HidDecoder with data/osteon-mannequin-hid.toml.
//
// Joints are numbered 0..31 in protocol order; a joint's position is a 12-bit absolute count
// (0..4095 per turn; the encoders send count & 0x0FFF).
#include <osteon/drivers/transport.hpp>
#include <osteon/firmware_bridge/can_decoder.hpp>

#include <cstddef>
#include <cstdint>
#include <span>

namespace osteon {

inline constexpr std::size_t kRefMaxJoints = 32;
inline constexpr std::size_t kRefJointsPerGroup = 4;
inline constexpr std::size_t kRefGroups = kRefMaxJoints / kRefJointsPerGroup;  // 8
inline constexpr std::uint32_t kRefCanBaseId = 0x100;  // classic CAN: 0x100 + group (0..7), 8 bytes
inline constexpr std::uint32_t kRefCanFdId = 0x120;    // CAN FD: all joints in one 64-byte frame
inline constexpr std::uint8_t kRefFdLen = 64;          // FD frame length (bytes 58..63 are zero)
inline constexpr std::size_t kRefPayloadLen = 58;      // FD / HID payload bytes carrying data
inline constexpr std::uint8_t kRefHidReportId = 0x01;
inline constexpr std::uint16_t kRefHidReportLen = 59;  // report id + the 58-byte payload

// Per-joint status bits (the encoders' diagnostics, e.g. an AS5048/AS5600's).
inline constexpr std::uint8_t kJointEncoderFault = 0x01;  // sensor not answering, parity error
inline constexpr std::uint8_t kJointMagnetRange = 0x02;   // magnet too weak or too strong
// Classic CAN carries one bit per joint: status != 0. FD and HID carry both bits.

// One classic frame: joints 4*group .. 4*group+3. counts / status: the group's 4 joints (status
// may be empty: all clear). counter: 4-bit rolling counter (low nibble used).
[[nodiscard]] CanFrame encode_reference_can_group(std::uint8_t group, std::span<const std::uint16_t> counts,
                                                  std::span<const std::uint8_t> status, std::uint8_t counter,
                                                  std::int64_t t_ns = 0) noexcept;

// All classic frames for counts.size() joints (ceil(n / 4) frames, n <= 32; joints of the last
// group beyond n are sent as 0). status: empty or one byte per joint. Writes at most out.size()
// frames and returns how many. Each frame carries the same counter. noexcept, no allocation.
std::size_t encode_reference_can(std::span<const std::uint16_t> counts, std::span<const std::uint8_t> status,
                                 std::uint8_t counter, std::span<CanFrame> out, std::int64_t t_ns = 0) noexcept;

// The CAN FD frame (id 0x120, 64 bytes, kCanFd | kCanFdBrs) with up to 32 joints.
[[nodiscard]] CanFrame encode_reference_canfd(std::span<const std::uint16_t> counts, std::span<const std::uint8_t> status,
                                              std::uint8_t counter, std::int64_t t_ns = 0) noexcept;

// The HID input report (report id 1, 59 bytes) with up to 32 joints.
[[nodiscard]] HidReport encode_reference_hid(std::span<const std::uint16_t> counts, std::span<const std::uint8_t> status,
                                             std::uint8_t counter, std::int64_t t_ns = 0) noexcept;

// The vendor-defined HID report descriptor of the report above (usage page 0xFF00).
[[nodiscard]] std::span<const std::uint8_t> reference_hid_descriptor() noexcept;

// Decoder configuration for data/osteon-mannequin.dbc: joint k -> channel first_channel + k,
// with its fault bit, rolling counter and CRC checked. fd: bind the FD message's signals instead
// of the classic ones.
[[nodiscard]] CanDecoderConfig reference_can_config(std::size_t joints, std::uint16_t first_channel = 0, bool fd = false);

}  // namespace osteon
