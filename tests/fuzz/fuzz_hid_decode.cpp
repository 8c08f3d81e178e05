// HID report decoding, cycle time: arbitrary reports (any length 0..64 and beyond, any bytes)
// through the reference report map (data/osteon-mannequin-hid.toml: counter and CRC checked).
// Records choose a raw report or a valid reference report (encoded from the input) with one bit
// flipped or not, so the fuzzer gets past the CRC. Checks: no crash or UB, readings finite, on
// the map's channels, 12-bit, every report counted exactly once, and nothing read past the
// report's length (a twin decoder sees the bytes past it inverted and must agree).
#include "fuzz_common.hpp"
#include "fuzz_input.hpp"

#include <osteon/firmware_bridge/hid_map.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>

#include <array>
#include <cmath>

#ifndef OSTEON_SOURCE_DIR
#error "OSTEON_SOURCE_DIR"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace osteon;
  static const HidReportMap map =
      *load_hid_map(std::filesystem::path(OSTEON_SOURCE_DIR) / "firmware_bridge/data/osteon-mannequin-hid.toml");
  HidDecoder dec(map);
  HidDecoder twin(map);  // sees every byte past the report's length inverted: must agree
  std::array<osteon::Reading, 40> twin_out{};
  osteon::fuzz::Input in(data, size);
  std::array<osteon::Reading, 40> out{};
  std::uint64_t reports = 0;
  std::int64_t t = 0;
  while (!in.empty() && reports < 512) {
    const std::uint8_t kind = in.u8();
    t += in.take<std::int16_t>();
    osteon::HidReport r;
    if ((kind & 1) == 0) {
      r.len = in.take<std::uint16_t>();  // even lengths beyond the 64-byte buffer
      in.bytes(r.data, sizeof r.data);
    } else {
      std::array<std::uint16_t, 32> counts{};
      std::array<std::uint8_t, 32> status{};
      const std::size_t joints = in.u8() % 33;
      for (auto& c : counts) c = in.take<std::uint16_t>();
      for (auto& s : status) s = (in.u8() & 0x0F) == 0 ? 0 : in.u8();
      r = encode_reference_hid(std::span(counts).first(joints), status, in.u8(), t);
      if ((kind & 2) != 0) {
        const std::uint16_t bit = in.take<std::uint16_t>();
        r.data[(bit >> 3) % 64] ^= static_cast<std::uint8_t>(1u << (bit & 7));
      }
      if ((kind & 4) != 0) r.len = in.u8();
    }
    r.t_ns = t;
    ++reports;
    const std::size_t cap = (kind >> 3) % 41;
    const std::size_t n = dec.decode(r, std::span(out).first(cap));
    OSTEON_FUZZ_CHECK(n <= cap);
    osteon::HidReport poisoned = r;
    for (std::size_t k = r.len; k < sizeof r.data; ++k) poisoned.data[k] = static_cast<std::uint8_t>(~r.data[k]);
    OSTEON_FUZZ_CHECK(twin.decode(poisoned, std::span(twin_out).first(cap)) == n);
    for (std::size_t k = 0; k < n; ++k)
      OSTEON_FUZZ_CHECK(out[k].channel == twin_out[k].channel && out[k].flags == twin_out[k].flags &&
                        out[k].value == twin_out[k].value);
    for (std::size_t k = 0; k < n; ++k) {
      OSTEON_FUZZ_CHECK(std::isfinite(out[k].value) && out[k].value >= 0.0 && out[k].value <= 4095.0);
      OSTEON_FUZZ_CHECK(out[k].channel < 32 && out[k].t_ns == t);
    }
  }
  const auto& c = dec.counters();
  OSTEON_FUZZ_CHECK(c.reports == reports);
  OSTEON_FUZZ_CHECK(c.decoded + c.unknown_report + c.short_reports + c.integrity.repeated + c.integrity.corrupted +
                        c.integrity.reordered ==
                    c.reports);
  return 0;
}
