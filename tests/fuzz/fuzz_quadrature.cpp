// The quadrature decoder on arbitrary edge streams: any line (A, B, Z, others), any level,
// timestamps that repeat (simultaneous edges), jump or go backwards. Invariants after every
// edge: the count moves by at most one; an edge repeating its line's level changes nothing and
// is counted as missed; the state follows the lines; every A/B/Z edge is counted; the counters
// are consistent; position and velocity readings are finite.
#include "fuzz_common.hpp"
#include "fuzz_input.hpp"

#include <osteon/firmware_bridge/quadrature.hpp>

#include <array>
#include <cmath>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace osteon;
  osteon::fuzz::Input in(data, size);
  const std::uint8_t setup = in.u8();
  QuadratureConfig cfg;
  cfg.line_a = 0;
  cfg.line_b = 1;
  cfg.line_z = (setup & 1) != 0 ? 2 : -1;
  cfg.reverse = (setup & 2) != 0;
  cfg.channel = 7;
  cfg.velocity_channel = (setup & 4) != 0 ? 8 : -1;
  cfg.velocity_edges = 1u + ((setup >> 3) & 7u);
  cfg.velocity_timeout_ns = 1 + in.take<std::uint16_t>() * 1000;
  QuadratureDecoder q(cfg, (setup & 0x40) != 0, (setup & 0x80) != 0);
  // Kernel timestamps: CLOCK_MONOTONIC, non-negative; the stream itself may still go backwards.
  std::int64_t t = std::int64_t{1} << 40;
  std::uint64_t ab_edges = 0;
  std::array<osteon::Reading, 2> out{};
  while (!in.empty()) {
    const std::uint8_t b = in.u8();
    osteon::GpioEdge e;
    e.line = static_cast<std::uint16_t>(b & 3);  // 0 A, 1 B, 2 Z, 3 another line
    e.rising = (b >> 2) & 1;
    const int step = (b >> 3) & 7;  // 0: same time (simultaneous), 7: backwards, else forwards
    if (step == 7)
      t -= in.u8() * 1000;
    else if (step != 0)
      t += std::int64_t{1} << (step * 4);
    e.t_ns = t;
    const std::int64_t before = q.count();
    const std::uint8_t state_before = q.state();
    const auto c0 = q.counters();
    q.on_edge(e);
    const auto& c = q.counters();
    OSTEON_FUZZ_CHECK(std::llabs(q.count() - before) <= 1);
    if (e.line == 3 || (e.line == 2 && cfg.line_z < 0)) {
      OSTEON_FUZZ_CHECK(c.other_lines == c0.other_lines + 1 && q.count() == before);
      continue;
    }
    OSTEON_FUZZ_CHECK(c.edges == c0.edges + 1);
    if (e.line == 2) continue;
    ++ab_edges;
    const std::uint8_t bit = e.line == 0 ? 1 : 2;
    OSTEON_FUZZ_CHECK(((q.state() & bit) != 0) == (e.rising != 0));  // the state follows the line
    OSTEON_FUZZ_CHECK((q.state() & ~bit & 3) == (state_before & ~bit & 3));
    if (((state_before & bit) != 0) == (e.rising != 0)) {  // a repeated level: a lost edge
      OSTEON_FUZZ_CHECK(c.missed_edges == c0.missed_edges + 1 && q.count() == before);
    }
    if (c.illegal != c0.illegal) OSTEON_FUZZ_CHECK(c.illegal == c0.illegal + 1);
    OSTEON_FUZZ_CHECK(c.counted <= ab_edges);
    if ((b & 0x40) != 0) {
      const std::int64_t now = t + static_cast<std::int64_t>(in.u8()) * 100'000;
      const std::size_t n = q.readings(out, now);
      OSTEON_FUZZ_CHECK(n == (cfg.velocity_channel >= 0 ? 2u : 1u));
      for (std::size_t k = 0; k < n; ++k) OSTEON_FUZZ_CHECK(std::isfinite(out[k].value));
      OSTEON_FUZZ_CHECK(out[0].value == static_cast<double>(q.position()));
    }
  }
  const auto& c = q.counters();
  OSTEON_FUZZ_CHECK(c.counted + c.missed_edges + c.illegal <= ab_edges + c.illegal);
  return 0;
}
