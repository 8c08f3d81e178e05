#pragma once
// Little-endian stores into a byte buffer (the wire formats), independent of the host's order.
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace osteon::detail {

template <class U>
inline void store_le(std::byte* p, U v) noexcept {
  static_assert(std::is_unsigned_v<U>);
  for (std::size_t i = 0; i < sizeof(U); ++i) p[i] = static_cast<std::byte>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xFFu);
}
inline void store_le_i64(std::byte* p, std::int64_t v) noexcept { store_le(p, static_cast<std::uint64_t>(v)); }
inline void store_le_f64(std::byte* p, double v) noexcept { store_le(p, std::bit_cast<std::uint64_t>(v)); }

}  // namespace osteon::detail
