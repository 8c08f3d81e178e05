#pragma once
// The cycle: readings in -> calibrate -> channel-to-DOF map -> stale policy -> limits ->
// local rotations (the rest local transform composed with the joint rotation, in the bone's
// own frame) -> forward kinematics -> per-bone pose outputs.
//
// Two paths, chosen once per PoseState (StepOptions::path):
//  - StepPath::fast (the default): the joint rotations in single precision, structure of arrays
//    over the bones, in loops GCC vectorises (SSE2 on x86-64, NEON on aarch64; scalar VFP on
//    armhf), with a polynomial sin/cos (|error| <= 2.4e-7 on the reduced half angle, see
//    fast_math.hpp); each joint rotation is then renormalised in double, composed with the
//    rest local rotation and chained through the hierarchy in double. Error against the
//    reference (tests/rt_core/step_accuracy_test.cpp, 10,000 random poses on the 13- and 64-bone
//    models): orientations within 1e-5 rad, positions within 1e-5 of the skeleton's size;
//    orientations unit and bone lengths constant to double precision (1e-12) as on the
//    reference path, since the chain itself is double.
//  - StepPath::reference: double throughout, scalar; the ground truth of the tests.
// The pose is recomputed from the joint angles every cycle (no integration), so nothing drifts.
//
// Outputs on demand (StepOptions::outputs, chosen once): the world pose (position and unit
// quaternion) and the flags always; the 3x3 / 4x4 matrices, the skinning matrix, the skinning
// dual quaternion and the angular velocity only when requested. An output not requested is
// never written after reset: its fields hold NaN, so a reader that forgot to request it sees
// the mistake at once. The selection is a per-cycle test outside the bone loops.
//
// Pose conventions (other tools read them): positions in the anatomy's units and world frame;
// orientations as unit quaternions written [w, x, y, z]; with every joint at its neutral
// value the pose equals the load-time frames (rotation columns = the bone's x, y, z axes,
// position = its centre).
#include <osteon/rt_core/skeleton_model.hpp>

#include <cstdint>
#include <span>
#include <string_view>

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

enum class StepPath : std::uint8_t {
  fast,       // single-precision SIMD joint rotations, double chain (the default)
  reference,  // double scalar throughout: the ground truth
};

// Optional per-bone outputs (a bit set); the world pose is always computed.
using PoseOutputs = std::uint8_t;
inline constexpr PoseOutputs kOutputWorldPose = 0;         // position + orientation (always)
inline constexpr PoseOutputs kOutputMatrices = 1;          // BonePose::rotation and ::transform
inline constexpr PoseOutputs kOutputSkinningMatrix = 2;    // BonePose::skinning
inline constexpr PoseOutputs kOutputDualQuaternion = 4;    // BonePose::skin_real, ::skin_dual
inline constexpr PoseOutputs kOutputAngularVelocity = 8;   // BonePose::angular_velocity
inline constexpr PoseOutputs kOutputAll = 15;

struct StepOptions {
  StepPath path = StepPath::fast;
  PoseOutputs outputs = kOutputWorldPose;
  friend bool operator==(const StepOptions&, const StepOptions&) = default;
};

// "fast" / "reference"; the output names "matrices", "skinning_matrix", "dual_quaternion",
// "angular_velocity" (config files and flags use these).
[[nodiscard]] const char* step_path_name(StepPath path) noexcept;
[[nodiscard]] bool parse_step_path(std::string_view name, StepPath& out) noexcept;
[[nodiscard]] bool parse_pose_output(std::string_view name, PoseOutputs& out) noexcept;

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
  std::array<glm::dquat, kMaxBones> previous_orientation{};  // last cycle's, for the velocity (fast path: kept only when it is requested)
  std::array<BonePose, kMaxBones> bones{};
  StepCounters counters;
  std::int64_t last_step_ns = 0;
  bool first = true;
  StepOptions options;  // set at construction or by configure(); step reads it

  // The fast path's working buffers (structure of arrays; index kMaxBones of the world arrays
  // is the identity, the "parent" of a root).
  alignas(64) std::array<float, 3 * kMaxBones> fast_half_angle{};  // reduced to [-pi/2, pi/2]
  alignas(64) std::array<float, 4 * kMaxBones> fast_joint{};       // w, x, y, z blocks of kMaxBones
  alignas(64) std::array<double, 4 * (kMaxBones + 1)> fast_world{};     // the chain: x, y, z, w per bone
  alignas(64) std::array<double, 4 * (kMaxBones + 1)> fast_position{};  // x, y, z, 0 per bone

  PoseState() = default;
  explicit PoseState(const SkeletonModel& model, StepOptions opts = {}) noexcept : options(opts) { reset(model); }
  // Every joint at neutral, every channel unseen (keeps the options). noexcept, no allocation.
  void reset(const SkeletonModel& model) noexcept;
  // Sets the path and the outputs, then resets. Load time (not while a cycle runs).
  void configure(const SkeletonModel& model, StepOptions opts) noexcept {
    options = opts;
    reset(model);
  }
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

// The reference path's cycle alone (what step does for StepPath::reference): the ground truth
// of the tests, whatever the state's options say.
StepStatus step_reference(const SkeletonModel& model, PoseState& state, std::span<const Reading> readings,
                          std::int64_t now_ns) noexcept;

// The fast path is compiled once per instruction set: "baseline" (the architecture's baseline:
// SSE2 on x86-64, NEON on aarch64, VFPv3-D16 on armhf) and, on x86-64, "avx2-fma" (AVX2 and FMA:
// four doubles or eight floats per instruction). One is chosen once, when the library is first
// used: the newest this CPU supports. Each is a complete cycle; tests run every supported one.
struct FastStepVariant {
  const char* name = "";
  bool supported = false;  // this CPU can run it
  StepStatus (*step)(const SkeletonModel&, PoseState&, std::span<const Reading>, std::int64_t) noexcept = nullptr;
  void (*forward_kinematics)(const SkeletonModel&, PoseState&) noexcept = nullptr;
};
[[nodiscard]] std::span<const FastStepVariant> fast_step_variants() noexcept;
[[nodiscard]] const FastStepVariant& fast_variant() noexcept;  // the one step uses

// The stages of step, usable alone (each noexcept, no allocation, O(bones)):
// forward kinematics from state.dof (local rotations, world orientation and position of the
// rotation centre) on state.options.path ...
void forward_kinematics(const SkeletonModel& model, PoseState& state) noexcept;
// ... (or on a given path) ...
void forward_kinematics_reference(const SkeletonModel& model, PoseState& state) noexcept;
void forward_kinematics_fast(const SkeletonModel& model, PoseState& state) noexcept;
// ... and the derived outputs of state.options.outputs (matrices, skinning matrix and dual
// quaternion, angular velocity over dt seconds; 0 for dt <= 0), in double from the world pose.
void compute_outputs(const SkeletonModel& model, PoseState& state, double dt) noexcept;

// The joint rotation (local, in the bone's frame) for DOF values q of joint j. noexcept.
[[nodiscard]] glm::dquat joint_rotation(const JointDef& joint, const double* q) noexcept;

// Recovers the DOF values of joint j from a local joint rotation (inverse of joint_rotation,
// for the principal range of the sequence). For tests and tools; not used by step.
[[nodiscard]] std::array<double, 3> joint_angles(const JointDef& joint, const glm::dquat& r) noexcept;

}  // namespace osteon
