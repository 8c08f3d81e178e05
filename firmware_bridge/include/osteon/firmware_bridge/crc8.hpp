#pragma once
// CRC-8/SAE-J1850 (the AUTOSAR E2E profile 1 CRC): polynomial 0x1D, initial value 0xFF, final
// XOR 0xFF, no reflection. Check value: crc8_sae_j1850("123456789") == 0x4B.
#include <array>
#include <cstdint>
#include <span>

namespace osteon {

namespace detail {
constexpr std::array<std::uint8_t, 256> make_crc8_table(std::uint8_t poly) noexcept {
  std::array<std::uint8_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned c = i;
    for (int b = 0; b < 8; ++b) c = (c & 0x80u) != 0 ? ((c << 1) ^ poly) & 0xFFu : (c << 1) & 0xFFu;
    t[i] = static_cast<std::uint8_t>(c);
  }
  return t;
}
inline constexpr std::array<std::uint8_t, 256> kCrc8J1850Table = make_crc8_table(0x1D);
}  // namespace detail

inline constexpr std::uint8_t kCrc8Polynomial = 0x1D;
inline constexpr std::uint8_t kCrc8Init = 0xFF;
inline constexpr std::uint8_t kCrc8XorOut = 0xFF;

// noexcept, no allocation, O(bytes).
[[nodiscard]] constexpr std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes) noexcept {
  std::uint8_t c = kCrc8Init;
  for (const std::uint8_t b : bytes) c = detail::kCrc8J1850Table[static_cast<std::uint8_t>(c ^ b)];
  return static_cast<std::uint8_t>(c ^ kCrc8XorOut);
}

}  // namespace osteon
