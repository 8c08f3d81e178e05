// The HID report map parser (TOML, osteon-hid-map/1) on arbitrary text; whatever loads is
// checked, turned into a HidDecoder and fed the reports that follow the text (after "%%").
#include "fuzz_common.hpp"
#include "fuzz_input.hpp"

#include <osteon/firmware_bridge/hid_map.hpp>

#include <array>
#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  osteon::fuzz::Input in(data, size);
  const std::string_view text = in.text_until_separator();
  auto map = osteon::parse_hid_map(text, "fuzz-hid.toml");
  if (!map) {
    OSTEON_FUZZ_CHECK(map.error().message.find("fuzz-hid.toml") != std::string::npos);
    return 0;
  }
  for (const auto& r : map->reports) {
    OSTEON_FUZZ_CHECK(r.length <= 64);
    for (const auto& f : r.fields) {
      OSTEON_FUZZ_CHECK(f.field.length >= 1 && f.field.length <= 64);
      OSTEON_FUZZ_CHECK(f.field.end_byte <= r.length);
      OSTEON_FUZZ_CHECK(std::isfinite(f.scale) && std::isfinite(f.offset));
      OSTEON_FUZZ_CHECK(f.channel < 65536);
      OSTEON_FUZZ_CHECK(f.fault_field < static_cast<int>(r.fields.size()));
    }
    OSTEON_FUZZ_CHECK(r.counter_field < static_cast<int>(r.fields.size()));
    OSTEON_FUZZ_CHECK(r.crc_field < static_cast<int>(r.fields.size()));
  }
  osteon::HidDecoder dec(std::move(*map));
  std::array<osteon::Reading, 80> out{};
  std::uint64_t reports = 0;
  while (!in.empty() && reports < 256) {
    osteon::HidReport r;
    r.len = in.u8();
    in.bytes(r.data, sizeof r.data);
    const std::size_t n = dec.decode(r, out);
    ++reports;
    OSTEON_FUZZ_CHECK(n <= out.size());
  }
  OSTEON_FUZZ_CHECK(dec.counters().reports == reports);
  return 0;
}
