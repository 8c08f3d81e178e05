#pragma once
// Frame integrity for the osteon reference protocol (docs/protocol.md): a 4-bit rolling counter
// that the sender increments by one (mod 16) per frame of a stream, and a CRC-8 (crc8.hpp).
//
// Policy (the same in every decoder): a frame whose CRC does not match is *corrupted* and
// dropped (no readings; the channels go stale through rt_core's stale policy). A frame whose
// counter equals the previous one is a *repeat* (a stuck sender or a duplicated frame) and is
// dropped too. A counter that jumps by k > 1 means k - 1 frames were *skipped* (lost): the
// frame itself is fresh and used. The first frame of a stream is accepted as is.
#include <cstdint>

namespace osteon {

struct IntegrityCounters {
  std::uint64_t accepted = 0;   // frames whose values were used
  std::uint64_t repeated = 0;   // frames dropped: counter did not advance
  std::uint64_t skipped = 0;    // frames lost in between (sum of jumps - 1)
  std::uint64_t corrupted = 0;  // frames dropped: CRC mismatch
};

enum class FrameVerdict : std::uint8_t { accepted, repeated, corrupted };

// One stream's counter state. noexcept, no allocation.
class RollingCounter {
 public:
  FrameVerdict check(std::uint8_t counter, bool crc_ok, IntegrityCounters& c) noexcept {
    if (!crc_ok) {
      ++c.corrupted;  // the counter of a corrupted frame is not trusted either: state unchanged
      return FrameVerdict::corrupted;
    }
    counter &= 0x0F;
    if (seen_) {
      const unsigned delta = (static_cast<unsigned>(counter) - last_) & 0x0Fu;
      if (delta == 0) {
        ++c.repeated;
        return FrameVerdict::repeated;
      }
      c.skipped += delta - 1u;
    }
    seen_ = true;
    last_ = counter;
    ++c.accepted;
    return FrameVerdict::accepted;
  }
  void reset() noexcept { seen_ = false; }
  [[nodiscard]] bool seen() const noexcept { return seen_; }
  [[nodiscard]] std::uint8_t last() const noexcept { return last_; }

 private:
  std::uint8_t last_ = 0;
  bool seen_ = false;
};

}  // namespace osteon
