#pragma once
// PoseFrame: one real-time cycle's pose as the outputs see it. Fixed capacity (kMaxBones), no
// heap: the real-time loop fills one per cycle and hands it to every Output::publish.
// Conventions (rt_core's): positions in the anatomy's units (metres for the built-in model) in
// the world frame; rotations unit quaternions [w, x, y, z]; bones in the model's order.
#include <osteon/rt_core/limits.hpp>
#include <osteon/rt_core/skeleton_model.hpp>
#include <osteon/rt_core/step.hpp>

#include <array>
#include <cstdint>

namespace osteon {

struct PoseFrameBone {
  std::array<double, 3> position{};          // anatomy units, world frame
  std::array<double, 4> rotation{1, 0, 0, 0};  // w, x, y, z
  std::uint8_t flags = 0;                    // kBoneStale | kBoneClamped | kBoneFaulted
};

struct PoseFrame {
  std::uint64_t seq = 0;           // +1 per cycle
  std::int64_t t_ns = 0;           // CLOCK_MONOTONIC of the cycle's read
  std::int64_t t_ns_first = 0;     // CLOCK_MONOTONIC of the first frame (same in every frame)
  std::int64_t wall_ns_first = 0;  // CLOCK_REALTIME of the first frame (same in every frame)
  std::uint32_t bone_count = 0;
  std::array<PoseFrameBone, kMaxBones> bones{};

  // The wall-clock time of this frame: wall_ns_first + (t_ns - t_ns_first).
  [[nodiscard]] std::int64_t wall_ns() const noexcept { return wall_ns_first + (t_ns - t_ns_first); }
};

// Copies the pose of every bone of `model` from `state` into `out` (and the given timing).
// noexcept, no allocation, no system call.
void fill_pose_frame(const SkeletonModel& model, const PoseState& state, std::uint64_t seq,
                     std::int64_t t_ns, std::int64_t t_ns_first, std::int64_t wall_ns_first,
                     PoseFrame& out) noexcept;

// Numbers the frames of one run: seq from 0, and the first frame's times kept. The first
// fill() reads CLOCK_REALTIME once (clock_gettime, a vDSO call on Linux' aarch64, armhf and
// x86-64); later fills make no call at all.
class PoseFrameSource {
 public:
  void fill(const SkeletonModel& model, const PoseState& state, std::int64_t t_ns, PoseFrame& out) noexcept;
  // Starts a new run (seq 0 again, first times re-sampled).
  void reset() noexcept { next_seq_ = 0; }
  [[nodiscard]] std::uint64_t next_seq() const noexcept { return next_seq_; }

 private:
  std::uint64_t next_seq_ = 0;
  std::int64_t t_ns_first_ = 0;
  std::int64_t wall_ns_first_ = 0;
};

}  // namespace osteon
