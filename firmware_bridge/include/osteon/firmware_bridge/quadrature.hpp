#pragma once
// x4 quadrature decoding from GPIO edge events (LinuxCNC's `encoder` component is the
// reference: a 16-entry table indexed by the previous and the current AB state).
//
// State = (B << 1) | A. Forward (count up) is A leading B: 00 -> 01 -> 11 -> 10 -> 00.
// Edges of A and B with the same timestamp are one simultaneous change (the kernel saw both
// lines move at once): a state jump of two steps, which is *illegal* (the direction is
// unknowable): counted, the count left as it was before both edges. An edge that repeats the
// level its line already has (an opposite edge was lost) is counted as a *missed edge* and
// changes nothing. Z rising latches the count (index pulse); the first one homes the encoder.
// Every member: noexcept, no allocation, O(1) per edge.
#include <osteon/drivers/transport.hpp>
#include <osteon/rt_core/step.hpp>

#include <array>
#include <cstdint>
#include <span>

namespace osteon {

struct QuadratureConfig {
  std::uint16_t line_a = 0;   // GpioEdge::line of each signal
  std::uint16_t line_b = 1;
  int line_z = 2;             // -1: no index line
  bool reverse = false;       // swap the counting direction
  std::uint16_t channel = 0;  // Reading::channel of the position (counts)
  int velocity_channel = -1;  // Reading::channel of the velocity (counts/s), -1: none
  unsigned velocity_edges = 4;             // edges the velocity spans (1..8)
  std::int64_t velocity_timeout_ns = 100'000'000;  // no edge for this long: velocity 0
};

struct QuadratureCounters {
  std::uint64_t edges = 0;         // A/B/Z edges handed in (other lines are ignored)
  std::uint64_t counted = 0;       // edges that moved the count
  std::uint64_t illegal = 0;       // two-step jumps (simultaneous A and B edges)
  std::uint64_t missed_edges = 0;  // edges repeating their line's level
  std::uint64_t index_pulses = 0;  // Z rising edges
  std::uint64_t other_lines = 0;
};

// The 4-bit table: index (previous state << 2) | current state -> -1, 0, +1, or kIllegal.
inline constexpr std::int8_t kQuadIllegal = 2;
inline constexpr std::array<std::int8_t, 16> kQuadTable = {
    //         cur: 00  01  10  11
    /* prev 00 */ 0, +1, -1, kQuadIllegal,
    /* prev 01 */ -1, 0, kQuadIllegal, +1,
    /* prev 10 */ +1, kQuadIllegal, 0, -1,
    /* prev 11 */ kQuadIllegal, -1, +1, 0};

class QuadratureDecoder {
 public:
  QuadratureDecoder() = default;
  // a, b: the lines' levels at start (read once when the lines are requested).
  explicit QuadratureDecoder(const QuadratureConfig& config, bool a = false, bool b = false) noexcept;

  void on_edge(const GpioEdge& e) noexcept;
  void on_edges(std::span<const GpioEdge> edges) noexcept {
    for (const auto& e : edges) on_edge(e);
  }

  [[nodiscard]] std::int64_t count() const noexcept { return count_; }  // since construction
  // Counts from the home (the first index pulse) once homed, else count().
  [[nodiscard]] std::int64_t position() const noexcept { return homed_ ? count_ - home_count_ : count_; }
  [[nodiscard]] bool homed() const noexcept { return homed_; }
  [[nodiscard]] std::int64_t index_count() const noexcept { return index_count_; }  // count at the last Z rising
  [[nodiscard]] std::int64_t index_t_ns() const noexcept { return index_t_ns_; }
  [[nodiscard]] std::uint8_t state() const noexcept { return state_; }
  // counts/s from the timestamps of the last velocity_edges counted edges; bounded by
  // 1 / (now - last edge) once that is longer, 0 after velocity_timeout_ns or a reversal.
  [[nodiscard]] double velocity(std::int64_t now_ns) const noexcept;
  [[nodiscard]] const QuadratureCounters& counters() const noexcept { return counters_; }

  // Position (and velocity) readings at now_ns; kReadingFault when an illegal transition or a
  // missed edge happened since the last call. Returns the readings written (<= out.size()).
  std::size_t readings(std::span<Reading> out, std::int64_t now_ns) noexcept;

 private:
  QuadratureConfig cfg_;
  std::uint8_t state_ = 0;
  std::int64_t count_ = 0;
  // The last A/B edge, to merge a simultaneous one into it.
  std::uint8_t state_before_last_ = 0;
  std::int8_t last_delta_ = 0;
  std::uint16_t last_line_ = 0xFFFF;
  std::int64_t last_t_ns_ = 0;
  bool have_last_ = false;
  // Ring of the last counted edges for the velocity.
  std::array<std::int64_t, 9> t_ring_{};
  std::array<std::int64_t, 9> c_ring_{};
  unsigned ring_n_ = 0, ring_head_ = 0;
  bool homed_ = false;
  std::int64_t home_count_ = 0, index_count_ = 0, index_t_ns_ = 0;
  std::uint64_t faults_reported_ = 0;
  QuadratureCounters counters_;

  void record(std::int64_t t_ns) noexcept;
  void unrecord() noexcept;
};

}  // namespace osteon
