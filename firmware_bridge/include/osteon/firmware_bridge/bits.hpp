#pragma once
// Bit fields inside a frame's payload: the one extraction routine every decoder uses.
//
// Numbering (the DBC convention): bit i is bit (i % 8) of byte (i / 8), bit 0 the least significant.
// - Intel (little endian, DBC `@1`): `start` is the field's least significant bit; the field runs
//   up through the bits and bytes.
// - Motorola (big endian, DBC `@0`): `start` is the field's most significant bit; the field runs
//   down within a byte and continues at bit 7 of the next byte (the "sawtooth").
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

namespace osteon {

struct BitField {
  std::uint16_t start = 0;     // see above; < 512 (64 bytes)
  std::uint8_t length = 0;     // 1..64 bits
  bool motorola = false;       // false: Intel / little endian
  bool is_signed = false;      // two's complement
  std::uint8_t end_byte = 0;   // one past the last byte the field touches: the payload must hold it
};

// A field of `length` bits at `start`, or nullopt when it does not fit in 64 bytes or length is
// not 1..64. Load time.
[[nodiscard]] std::optional<BitField> make_bit_field(std::uint32_t start, std::uint32_t length, bool motorola,
                                                     bool is_signed) noexcept;

// The field's raw bits (zero-extended). Precondition: data.size() >= f.end_byte (decoders check
// the frame length first). noexcept, no allocation, at most 9 byte steps.
[[nodiscard]] inline std::uint64_t extract_bits(std::span<const std::uint8_t> data, const BitField& f) noexcept {
  std::uint64_t v = 0;
  if (!f.motorola) {
    unsigned bit = f.start;
    unsigned got = 0;
    while (got < f.length) {
      const unsigned off = bit & 7u;
      const unsigned take = (8u - off) < (f.length - got) ? (8u - off) : (f.length - got);
      const std::uint64_t part = (static_cast<std::uint64_t>(data[bit >> 3]) >> off) & ((1u << take) - 1u);
      v |= part << got;
      got += take;
      bit += take;
    }
  } else {
    unsigned byte = static_cast<unsigned>(f.start) >> 3;
    unsigned off = f.start & 7u;  // position of the most significant remaining bit in this byte
    unsigned rem = f.length;
    while (rem > 0) {
      const unsigned take = (off + 1u) < rem ? (off + 1u) : rem;
      const std::uint64_t part = (static_cast<std::uint64_t>(data[byte]) >> (off + 1u - take)) & ((1u << take) - 1u);
      v = (take == 64u ? 0u : (v << take)) | part;
      rem -= take;
      ++byte;
      off = 7;
    }
  }
  return v;
}

// The field as a signed integer (sign-extended when is_signed), as a double.
[[nodiscard]] inline double field_value(std::uint64_t raw, const BitField& f) noexcept {
  if (f.is_signed && f.length < 64 && ((raw >> (f.length - 1u)) & 1u) != 0) {
    raw |= ~std::uint64_t{0} << f.length;
  }
  return f.is_signed ? static_cast<double>(static_cast<std::int64_t>(raw)) : static_cast<double>(raw);
}

// Writes the low `length` bits of `value` into the field (the inverse of extract_bits), for the
// encoders. Precondition as for extract_bits.
inline void insert_bits(std::span<std::uint8_t> data, const BitField& f, std::uint64_t value) noexcept {
  if (!f.motorola) {
    unsigned bit = f.start;
    unsigned put = 0;
    while (put < f.length) {
      const unsigned off = bit & 7u;
      const unsigned take = (8u - off) < (f.length - put) ? (8u - off) : (f.length - put);
      const unsigned mask = ((1u << take) - 1u) << off;
      const unsigned part = (static_cast<unsigned>(value >> put) << off) & mask;
      data[bit >> 3] = static_cast<std::uint8_t>((data[bit >> 3] & ~mask) | part);
      put += take;
      bit += take;
    }
  } else {
    unsigned byte = static_cast<unsigned>(f.start) >> 3;
    unsigned off = f.start & 7u;
    unsigned rem = f.length;
    while (rem > 0) {
      const unsigned take = (off + 1u) < rem ? (off + 1u) : rem;
      rem -= take;
      const unsigned shift = off + 1u - take;
      const unsigned mask = ((1u << take) - 1u) << shift;
      const unsigned part = (static_cast<unsigned>(value >> rem) << shift) & mask;
      data[byte] = static_cast<std::uint8_t>((data[byte] & ~mask) | part);
      ++byte;
      off = 7;
    }
  }
}

}  // namespace osteon
