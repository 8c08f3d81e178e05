// CAN frame decoding, cycle time: arbitrary frames (classic and FD, any id, flags, length and
// payload) through the reference protocol's decoders (classic and FD, data/osteon-mannequin.dbc
// with counter and CRC checks) and a CiA 406 decoder. Records of the input choose between a raw
// frame and a valid reference frame (encoded from the input) with one bit flipped or not, so the
// fuzzer gets past the CRC. Checks: no crash or UB, readings finite, on bound channels, within
// the output span, every frame counted exactly once, and nothing read past the frame's length
// (twin decoders see the bytes past it inverted and must give the same readings).
#include "fuzz_common.hpp"
#include "fuzz_input.hpp"

#include <osteon/firmware_bridge/can_decoder.hpp>
#include <osteon/firmware_bridge/cia406.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>

#include <array>
#include <cmath>

#ifndef OSTEON_SOURCE_DIR
#error "OSTEON_SOURCE_DIR"
#endif

namespace {

const osteon::Dbc& reference_dbc() {
  static const osteon::Dbc dbc =
      *osteon::load_dbc(std::filesystem::path(OSTEON_SOURCE_DIR) / "firmware_bridge/data/osteon-mannequin.dbc");
  return dbc;
}

void check_counts(const osteon::CanDecoderCounters& c) {
  // Each frame ends in exactly one bucket.
  OSTEON_FUZZ_CHECK(c.decoded + c.unknown_id + c.short_frames + c.not_data + c.integrity.repeated +
                        c.integrity.corrupted + c.integrity.reordered ==
                    c.frames);
  OSTEON_FUZZ_CHECK(c.decoded == c.integrity.accepted || c.integrity.accepted == 0);
}

void check_out(std::span<const osteon::Reading> r, std::size_t n, std::size_t cap, std::uint16_t channels,
               std::int64_t t) {
  OSTEON_FUZZ_CHECK(n <= cap);
  for (std::size_t k = 0; k < n; ++k) {
    OSTEON_FUZZ_CHECK(std::isfinite(r[k].value));
    OSTEON_FUZZ_CHECK(r[k].channel < channels);
    OSTEON_FUZZ_CHECK(r[k].t_ns == t);
    OSTEON_FUZZ_CHECK(r[k].value >= 0.0 && r[k].value <= 4095.0);  // 12-bit counts
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace osteon;
  // Built once, copied fresh for every input (a decoder has state: the rolling counters).
  static const CanDecoder classic0 = *CanDecoder::create(reference_dbc(), reference_can_config(32, 0, false));
  static const CanDecoder fd0 = *CanDecoder::create(reference_dbc(), reference_can_config(32, 0, true));
  CanDecoder classic = classic0, fd = fd0;
  // Twins fed the same frames with every byte past the frame's length inverted: "never reads
  // past the frame's length" means they give the same readings and counters.
  CanDecoder classic_twin = classic0, fd_twin = fd0;
  std::array<osteon::Reading, 40> twin_out{};
  Cia406Config cc;
  cc.node_id = 5;
  cc.channel = 3;
  cc.position_bytes = static_cast<std::uint8_t>(1 + (size % 8));
  Cia406Decoder cia(cc);
  osteon::fuzz::Input in(data, size);
  std::array<osteon::Reading, 40> out{};
  std::uint64_t frames = 0;
  std::int64_t t = 0;
  while (!in.empty() && frames < 512) {
    const std::uint8_t kind = in.u8();
    t += in.take<std::int16_t>();  // timestamps may go backwards
    osteon::CanFrame f;
    if ((kind & 3) == 0) {  // raw frame: anything the kernel could hand over, and more
      f.id = in.take<std::uint32_t>();
      f.len = in.u8();
      f.flags = in.u8();
      in.bytes(f.data, sizeof f.data);
    } else if ((kind & 3) == 1 || (kind & 3) == 2) {  // a valid reference frame, maybe damaged
      std::array<std::uint16_t, 32> counts{};
      std::array<std::uint8_t, 32> status{};
      for (auto& c : counts) c = in.take<std::uint16_t>();
      for (auto& s : status) s = (in.u8() & 0x0F) == 0 ? 0 : in.u8();
      const std::uint8_t counter = in.u8();
      f = (kind & 3) == 1 ? encode_reference_can_group(static_cast<std::uint8_t>((kind >> 2) & 7),
                                                       std::span(counts).first(4), std::span(status).first(4), counter, t)
                          : encode_reference_canfd(counts, status, counter, t);
      if ((kind & 0x20) != 0) {  // flip one bit
        const std::uint16_t bit = in.take<std::uint16_t>();
        f.data[(bit >> 3) % 64] ^= static_cast<std::uint8_t>(1u << (bit & 7));
      }
      if ((kind & 0x40) != 0) f.len = in.u8();  // a wrong length
    } else {  // CANopen: heartbeat / TPDO1 of node 5 or another one
      const std::uint8_t node = (kind & 0x40) != 0 ? 5 : in.u8();
      f.id = ((kind & 0x20) != 0 ? kCanOpenHeartbeat : kCanOpenTpdo1) + node;
      f.len = in.u8() % 9;
      in.bytes(f.data, 8);
    }
    f.t_ns = t;
    ++frames;
    osteon::CanFrame poisoned = f;
    for (std::size_t k = f.len; k < sizeof f.data; ++k) poisoned.data[k] = static_cast<std::uint8_t>(~f.data[k]);
    auto same = [&](std::size_t n, std::size_t m) {
      OSTEON_FUZZ_CHECK(n == m);
      for (std::size_t k = 0; k < n; ++k)
        OSTEON_FUZZ_CHECK(out[k].channel == twin_out[k].channel && out[k].flags == twin_out[k].flags &&
                          out[k].value == twin_out[k].value);
    };
    std::size_t n = classic.decode(f, out);
    check_out(out, n, out.size(), 32, t);
    same(n, classic_twin.decode(poisoned, twin_out));
    n = fd.decode(f, std::span(out).first(kind % 41));  // also a too-small output span
    check_out(out, n, kind % 41, 32, t);
    same(n, fd_twin.decode(poisoned, std::span(twin_out).first(kind % 41)));
    n = cia.decode(f, out);
    OSTEON_FUZZ_CHECK(n <= 1);
    if (n == 1) {
      OSTEON_FUZZ_CHECK(std::isfinite(out[0].value) && out[0].channel == 3);
      OSTEON_FUZZ_CHECK(out[0].value >= 0.0 && out[0].value <= 18446744073709551616.0);
    }
  }
  OSTEON_FUZZ_CHECK(classic.counters().frames == frames && fd.counters().frames == frames);
  check_counts(classic.counters());
  check_counts(fd.counters());
  return 0;
}
