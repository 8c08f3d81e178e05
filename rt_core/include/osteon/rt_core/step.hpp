#pragma once
// The cycle: readings in -> calibrate -> channel-to-DOF map -> stale policy -> limits ->
// local rotations (the rest local transform composed with the joint rotation, in the bone's
// own frame) -> forward kinematics -> per-bone pose outputs.
//
// Precision: double throughout. The pose is recomputed from the joint angles every cycle (no
// integration), so nothing drifts; double keeps positions exact to far below 1e-5 of the
// skeleton's size and costs little on the boards' FPUs (aarch64, and armhf's VFPv3/v4).
//
// Pose conventions (other tools read them): positions in the anatomy's units and world frame;
// orientations as unit quaternions written [w, x, y, z]; with every joint at its neutral
// value the pose equals the load-time frames (rotation columns = the bone's x, y, z axes,
// position = its centre).
#include <osteon/rt_core/skeleton_model.hpp>

#include <cstdint>
#include <span>

namespace osteon {

struct Reading {
  std::uint16_t channel = 0;  // index in the model's channel order
  std::uint8_t flags = 0;     // kReadingFault: the device reported this value as bad
  double value = 0.0;         // raw counts (absolute / incremental) or radians (angle)
  std::int64_t t_ns = 0;      // CLOCK_MONOTONIC nanoseconds when it was read
};
inline constexpr std::uint8_t kReadingFault = 1;

// Per-bone flags of the last cycle.
inline constexpr std::uint8_t kBoneStale = 1;    // a channel of its joint is stale (policy applied)
inline constexpr std::uint8_t kBoneClamped = 2;  // a DOF was clamped to its limit
inline constexpr std::uint8_t kBoneFaulted = 4;  // a channel of its joint reported a fault

struct BonePose {
  glm::dvec3 position{0.0};          // world position of the rotation centre
  glm::dquat orientation{1, 0, 0, 0};  // world orientation, unit, w >= 0
  glm::dmat3 rotation{1.0};          // columns: the bone's x, y, z axes in the world
  glm::dmat4 transform{1.0};         // local -> world
  glm::dmat4 skinning{1.0};          // transform * inverse(rest transform): applied to the rest mesh
  glm::dquat skin_real{1, 0, 0, 0};  // the skinning transform as a unit dual quaternion
  glm::dquat skin_dual{0, 0, 0, 0};
  glm::dvec3 angular_velocity{0.0};  // world frame, rad/s, from the last two cycles
  std::uint8_t flags = 0;
};

struct StepCounters {
  std::uint64_t cycles = 0;
  std::uint64_t readings = 0;
  std::uint64_t unknown_channel_readings = 0;  // channel index beyond the model: ignored
  std::uint64_t rejected_readings = 0;         // non-finite values, or values whose calibration overflows: a fault
  std::uint64_t backward_readings = 0;         // stamped before the channel's last reading: ignored
  std::uint32_t stale_channels = 0;            // this cycle
  std::uint32_t faulted_channels = 0;          // this cycle
  std::uint32_t clamped_dofs = 0;              // this cycle
};

// Pinocchio's "Data": every per-cycle buffer, sized once from the model.
struct PoseState {
  std::array<ChannelState, kMaxChannels> channels{};
  std::array<double, kMaxDofs> dof{};            // radians, after stale policy and limits
  std::array<double, kMaxDofs> dof_last_good{};  // the last value from fresh channels
  std::array<double, kMaxDofs> dof_stale_from{}; // value when it went stale
  std::array<std::int64_t, kMaxDofs> dof_stale_since{};
  std::array<std::uint8_t, kMaxDofs> dof_stale{};
  std::array<glm::dquat, kMaxBones> local_rotation{};
  std::array<glm::dquat, kMaxBones> previous_orientation{};  // last cycle's, for the velocity
  std::array<BonePose, kMaxBones> bones{};
  StepCounters counters;
  std::int64_t last_step_ns = 0;
  bool first = true;

  PoseState() = default;
  explicit PoseState(const SkeletonModel& model) noexcept { reset(model); }
  // Every joint at neutral, every channel unseen. noexcept, no allocation.
  void reset(const SkeletonModel& model) noexcept;
};

enum class StepStatus : std::uint8_t {
  ok,        // every channel fresh, nothing clamped
  degraded,  // some joint is stale, faulted or clamped (per-bone flags say which); pose valid
};

// One cycle at time now_ns (CLOCK_MONOTONIC ns of the cycle's read). Readings may come in any
// order; several readings of one channel: the last wins. noexcept, no allocation, no locks,
// no system calls; O(readings + channels + terms + bones).
StepStatus step(const SkeletonModel& model, PoseState& state, std::span<const Reading> readings,
                std::int64_t now_ns) noexcept;

// The stages of step, usable alone (each noexcept, no allocation, O(bones)):
// forward kinematics from state.dof (local rotations, world orientation and position of the
// rotation centre) ...
void forward_kinematics(const SkeletonModel& model, PoseState& state) noexcept;
// ... and the derived outputs (matrices, skinning matrix and dual quaternion, angular velocity
// over dt seconds; 0 for dt <= 0).
void compute_outputs(const SkeletonModel& model, PoseState& state, double dt) noexcept;

// The joint rotation (local, in the bone's frame) for DOF values q of joint j. noexcept.
[[nodiscard]] glm::dquat joint_rotation(const JointDef& joint, const double* q) noexcept;

// Recovers the DOF values of joint j from a local joint rotation (inverse of joint_rotation,
// for the principal range of the sequence). For tests and tools; not used by step.
[[nodiscard]] std::array<double, 3> joint_angles(const JointDef& joint, const glm::dquat& r) noexcept;

}  // namespace osteon
