#pragma once
// The fault campaign: the library's pipeline (osteon::Pipeline::cycle: sources, decoders,
// step) built from the test mannequin configs (tests/data/mannequins: CAN + a GPIO quadrature
// elbow, or HID), its transports simulated by hil_mocks' SimulatedMannequin
// (tests/hil_mocks/simulated_pipeline.hpp), driven through every injected fault of the mock
// transports and the mock mannequin, alone and in combinations, at seeded random times, for a
// fixed number of 1 kHz cycles per run. After each run it checks:
//   alive       the run completed (no crash, no exception, step never failed)
//   bounded     every cycle handled a bounded number of items (at most one receive() span of
//               frames / reports and one of edges: the sources' own spans) and no reading was
//               lost for want of room (no cycle filled the pipeline's reading span): a fault
//               never makes a cycle do unbounded work
//   counted     every injected fault shows in the counter that should see it (exactly, when
//               alone: e.g. CRC failures == frames corrupted; at least once in combinations,
//               unless another fault withheld its frames at the same time: "masked")
//   rigid       every cycle's pose finite, orientations unit, bone lengths constant (1e-9)
//   recovered   100 ms after the last fault cleared, every channel matches the scripted motion
//               within the encoder's resolution (0.5 counts: rounding) and every transport
//               brings all its readings, every cycle until the end
// Wall time per cycle is measured and reported, not asserted (emulators and shared machines
// make it noise); what is asserted is deterministic.
#include "../hil_mocks/simulated_pipeline.hpp"

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace osteon::faults {

enum class Fault : std::uint8_t {
  can_drop,         // frames lost on the bus           -> rolling counter: skipped
  can_corrupt,      // a bit flipped                    -> CRC: corrupted
  can_duplicate,    // frames delivered twice           -> rolling counter: repeated
  can_freeze,       // a gateway repeating its last frame -> repeated
  can_delay,        // frames late (queue held)         -> arrive late, no fault, values exact
  bus_off,          // controller bus-off, then restart -> link error counted, channels stale
  status_bits,      // encoder fault / magnet range bit -> bone kBoneFaulted
  out_of_range,     // a count beyond the joint's limit -> bone kBoneClamped
  sensor_freeze,    // a sensor stuck at its last count -> not detectable (valid frames); must recover
  hid_unplug,       // USB unplug, then replug          -> reconnect counted, channels stale
  hid_corrupt,      // a bit flipped in a HID report    -> CRC: corrupted
  hid_drop,         // HID reports lost                 -> rolling counter: skipped
  quad_glitch,      // an extra edge pair on A or B     -> counted by the line, position net 0
  quad_illegal,     // A and B change in the same instant -> illegal transition counted
};
inline constexpr int kFaultKinds = 14;
const char* fault_name(Fault f) noexcept;

struct CampaignOptions {
  std::uint64_t seed = 1;
  int runs_per_kind = 2;    // each kind alone
  int combination_runs = 8; // 2 or 3 kinds at once, random
  int cycles = 800;         // 1 kHz cycles per run (0.8 s simulated)
};

struct KindResult {
  int runs = 0;    // runs that injected this kind (alone or combined)
  int passed = 0;
  int masked = 0;  // passed, but another fault of the run withheld its frames: not counted
  std::vector<std::string> failures;
};

struct CampaignResult {
  std::map<Fault, KindResult> kinds;
  int runs = 0, passed = 0;
  std::uint64_t cycles = 0;
  double worst_cycle_us = 0.0;  // wall time, informative only
  std::vector<std::string> failures;  // "run 7 (seed ...; can_drop+bus_off): what failed"
};

CampaignResult run_campaign(const CampaignOptions& options);
std::string format_table(const CampaignResult& r);

}  // namespace osteon::faults
