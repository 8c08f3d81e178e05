// The DBC loader on arbitrary text; whatever loads is checked for the invariants the decoder
// relies on, then bound signal by signal into a CanDecoder and fed the frames that follow the
// text (after a line "%%").
#include "fuzz_common.hpp"
#include "fuzz_input.hpp"

#include <osteon/firmware_bridge/can_decoder.hpp>
#include <osteon/firmware_bridge/dbc.hpp>

#include <array>
#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  osteon::fuzz::Input in(data, size);
  const std::string_view text = in.text_until_separator();
  auto dbc = osteon::parse_dbc(text, "fuzz.dbc");
  if (!dbc) {
    OSTEON_FUZZ_CHECK(dbc.error().message.find("fuzz.dbc") != std::string::npos);
    return 0;
  }
  osteon::CanDecoderConfig cfg;
  std::uint16_t ch = 0;
  for (const auto& m : dbc->messages) {
    OSTEON_FUZZ_CHECK(m.dlc <= 64);
    for (const auto& s : m.signals) {
      OSTEON_FUZZ_CHECK(s.field.length >= 1 && s.field.length <= 64);
      OSTEON_FUZZ_CHECK(s.field.end_byte <= m.dlc && s.field.start < 512);  // within the message
      OSTEON_FUZZ_CHECK(std::isfinite(s.factor) && std::isfinite(s.offset));
      if (cfg.bindings.size() < 256) {
        cfg.bindings.push_back({m.name + "." + s.name, ch, (ch & 1) != 0, {}});
        ++ch;
      }
    }
  }
  auto dec = osteon::CanDecoder::create(*dbc, cfg);
  if (!dec) {  // e.g. duplicate message names: a clear error
    OSTEON_FUZZ_CHECK(!dec.error().message.empty());
    return 0;
  }
  std::array<osteon::Reading, 64> out{};
  std::uint64_t frames = 0;
  while (!in.empty() && frames < 256) {
    osteon::CanFrame f;
    const std::uint8_t pick = in.u8();
    f.id = dbc->messages.empty() || (pick & 0x80) ? in.take<std::uint32_t>()
                                                   : dbc->messages[pick % dbc->messages.size()].id;
    f.len = in.u8();
    f.flags = in.u8();
    in.bytes(f.data, sizeof f.data);
    const std::size_t n = dec->decode(f, out);
    ++frames;
    OSTEON_FUZZ_CHECK(n <= out.size());
    for (std::size_t k = 0; k < n; ++k) OSTEON_FUZZ_CHECK(out[k].channel < ch);
  }
  OSTEON_FUZZ_CHECK(dec->counters().frames == frames);
  return 0;
}
