#pragma once
// Per-channel calibration: raw encoder values to joint-side radians.
//   angle = direction * 2*pi * (unwrapped - zero_offset) / (counts_per_rev * gear_ratio)
// `absolute`: a single-turn absolute encoder, values in [0, counts_per_rev); rollovers are
//   unwrapped into a continuous count (a jump of more than half a turn between two readings is
//   taken as a rollover). The first reading is placed within half a turn of zero_offset.
// `incremental`: a counter of `counter_bits` bits (wraps modulo 2^bits), counts_per_rev counts
//   per encoder revolution (x4 quadrature edges if that is what the decoder counts).
// `angle`: the value already is radians (after direction, gear ratio and zero offset in
//   radians: angle = direction * (value - zero_offset) / gear_ratio).
// Smoothing, optional: `lowpass` (first order, cutoff_hz) or `one_euro` (Casiez et al. 2012:
//   min_cutoff_hz, beta, d_cutoff_hz; the cutoff rises with speed, so slow motion is smoothed
//   and fast motion is not lagged).
#include <osteon/rt_core/error.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace osteon {

enum class ChannelKind : std::uint8_t { absolute, incremental, angle };
enum class FilterKind : std::uint8_t { none, lowpass, one_euro };

struct FilterConfig {
  FilterKind kind = FilterKind::none;
  double cutoff_hz = 10.0;      // lowpass
  double min_cutoff_hz = 1.0;   // one_euro: cutoff at rest
  double beta = 0.0;            // one_euro: cutoff increase per rad/s of speed
  double d_cutoff_hz = 1.0;     // one_euro: cutoff of the speed estimate
};

struct ChannelCalibration {
  ChannelKind kind = ChannelKind::absolute;
  double counts_per_rev = 4096.0;  // absolute / incremental
  double gear_ratio = 1.0;         // encoder turns per joint turn
  double direction = 1.0;          // +1 or -1
  double zero_offset = 0.0;        // counts (radians for kind angle); the calibration file sets it
  unsigned counter_bits = 32;      // incremental: counter width, 1..63
  std::int64_t stale_timeout_ns = 50'000'000;  // a channel without a reading this long is stale
  FilterConfig filter;
};

// Cycle-time state of one channel (part of PoseState).
struct ChannelState {
  bool seen = false;       // at least one reading since start
  bool faulted = false;    // the last reading carried a fault flag, or a value that is not
                           // finite or whose calibration is not (then the state is unchanged)
  double last_raw = 0.0;
  double unwrapped = 0.0;  // continuous counts
  double angle = 0.0;      // calibrated, unfiltered (radians)
  double filtered = 0.0;   // after smoothing (radians): what the joints use
  double speed = 0.0;      // one_euro: filtered derivative (rad/s)
  std::int64_t last_ns = 0;
  std::uint32_t rollovers = 0;
};

// Updates `state` with one raw reading taken at t_ns. noexcept, no allocation, O(1).
void calibrate_reading(const ChannelCalibration& cal, ChannelState& state, double raw,
                       std::int64_t t_ns) noexcept;

// The versioned calibration file ("osteon-calibration/1", TOML, with a CRC-32 trailer line):
// per channel name, its zero offset. Written atomically.
struct CalibrationEntry {
  std::string channel;
  double zero_offset = 0.0;
};
struct CalibrationSet {
  std::vector<CalibrationEntry> entries;
};

// Low-level file operations, replaceable so that tests can fail a write part-way.
struct FileOps {
  long (*write)(int fd, const void* data, unsigned long size) = nullptr;  // nullptr: ::write
};

[[nodiscard]] Result<void> save_calibration(const CalibrationSet& set, const std::filesystem::path& path,
                                            const FileOps& ops = {});
[[nodiscard]] Result<CalibrationSet> load_calibration(const std::filesystem::path& path);
[[nodiscard]] Result<CalibrationSet> parse_calibration(const std::string& text, const std::string& source);

}  // namespace osteon
