#pragma once
// Frame integrity for the osteon reference protocol (docs/protocol.md): a 4-bit rolling counter
// that the sender increments by one (mod 16) per frame of a stream, and a CRC-8 (crc8.hpp).
//
// Policy (the same in every decoder): a frame whose CRC does not match is *corrupted* and
// dropped (no readings; the channels go stale through rt_core's stale policy). A frame whose
// counter equals the previous one is a *repeat* (a stuck sender or a duplicated frame) and is
// dropped too. A counter that steps forward by k = 2..7 means k - 1 frames were *skipped* (lost):
// the frame itself is fresh and used. Only steps within half the counter's range (1..7) are
// forward: a step of 8..15 (the counter moved back by 1..8) is an older frame delivered late,
// *reordered* (a gateway, a bridge, a second path): dropped and counted, the stream's state
// unchanged, so it never replaces newer values nor moves a channel's time back.
// Resynchronisation (as AUTOSAR E2E's SyncCounter): after 7 or more frames lost in a row, or a
// sender that restarted, the counter is outside the forward window too; when kResyncFrames
// such frames in a row follow each other by forward steps, the stream has moved on: the last
// of them is accepted as the new start (counted in `resyncs`, the gap's length is unknown), the
// others were counted as reordered. The first frame of a stream is accepted as is.
#include <cstdint>

namespace osteon {

struct IntegrityCounters {
  std::uint64_t accepted = 0;   // frames whose values were used
  std::uint64_t repeated = 0;   // frames dropped: counter did not advance
  std::uint64_t skipped = 0;    // frames lost in between (sum of jumps - 1)
  std::uint64_t corrupted = 0;  // frames dropped: CRC mismatch
  std::uint64_t reordered = 0;  // frames dropped: counter not within 1..7 ahead (an older frame)
  std::uint64_t resyncs = 0;    // streams restarted from a frame after kResyncFrames in sequence
};

enum class FrameVerdict : std::uint8_t { accepted, repeated, corrupted, reordered };

// Forward steps accepted: 1 .. kMaxCounterStep (within half the 4-bit counter's range).
inline constexpr unsigned kMaxCounterStep = 7;
// Frames outside the window, in sequence with each other, after which the stream resyncs.
inline constexpr unsigned kResyncFrames = 3;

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
        outside_ = 0;
        return FrameVerdict::repeated;
      }
      if (delta > kMaxCounterStep) {
        const unsigned step = (static_cast<unsigned>(counter) - pending_) & 0x0Fu;
        outside_ = static_cast<std::uint8_t>(outside_ > 0 && step >= 1 && step <= kMaxCounterStep ? outside_ + 1 : 1);
        pending_ = counter;
        if (outside_ < kResyncFrames) {
          ++c.reordered;
          return FrameVerdict::reordered;
        }
        ++c.resyncs;
      } else {
        c.skipped += delta - 1u;
      }
    }
    outside_ = 0;
    seen_ = true;
    last_ = counter;
    ++c.accepted;
    return FrameVerdict::accepted;
  }
  void reset() noexcept {
    seen_ = false;
    outside_ = 0;
  }
  [[nodiscard]] bool seen() const noexcept { return seen_; }
  [[nodiscard]] std::uint8_t last() const noexcept { return last_; }

 private:
  std::uint8_t last_ = 0;
  std::uint8_t pending_ = 0;   // the last frame outside the window
  std::uint8_t outside_ = 0;   // frames outside the window in a row, in sequence
  bool seen_ = false;
};

}  // namespace osteon
