#pragma once
// SkeletonModel: everything constant about a mannequin's skeleton, built once at load time
// from the bone frames and the rig (channels, joints, transmissions), then immutable.
// Bones are ordered parent before child. Capacities are compile-time (limits.hpp); a model
// beyond them is refused, never truncated.
#include <osteon/rt_core/calibration.hpp>
#include <osteon/rt_core/error.hpp>
#include <osteon/rt_core/frame.hpp>
#include <osteon/rt_core/limits.hpp>

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace osteon {

enum class JointType : std::uint8_t { hinge = 1, universal = 2, ball = 3 };  // value = DOF count

// Intrinsic rotation sequences about the bone's local axes: R = R(a1, q1) R(a2, q2) R(a3, q3).
// Cardan (three different axes) and proper Euler (first = last) sequences.
enum class EulerSequence : std::uint8_t { xyz, xzy, yxz, yzx, zxy, zyx, xyx, xzx, yxy, yzy, zxz, zyz };

// What a joint does when one of its channels is stale or faulted.
enum class StalePolicy : std::uint8_t {
  hold,     // keep the last good value
  neutral,  // go back to the neutral value linearly over return_time_ns
};

// Limit policy (documented, the only one): a DOF outside [lower, upper] is clamped to the
// nearer bound and the bone is flagged `clamped` for that cycle.
struct JointDef {
  std::uint16_t bone = 0;           // index in the model's bone order
  JointType type = JointType::hinge;
  std::uint8_t dofs = 1;
  std::array<glm::dvec3, kMaxDofsPerJoint> axes{};  // unit axes in the bone's local frame
  std::array<double, kMaxDofsPerJoint> neutral{};   // radians: the value at which the joint is at rest
  std::array<double, kMaxDofsPerJoint> lower{};     // radians
  std::array<double, kMaxDofsPerJoint> upper{};     // radians
  std::uint16_t first_dof = 0;      // index of this joint's first DOF in the model's DOF vector
  StalePolicy stale = StalePolicy::hold;
  std::int64_t return_time_ns = 500'000'000;
};

// dof_value += gain * channel_angle, summed over the terms of a DOF: one-to-one with a ratio,
// or coupled / differential transmissions (two encoders sharing two DOFs).
struct TransmissionTerm {
  std::uint16_t dof = 0;
  std::uint16_t channel = 0;
  double gain = 1.0;
};

// The fast path's joint constants, precomputed by build_skeleton_model (see step.hpp): structure
// of arrays, every bone with three DOF slots (slot k of bone b at k * kMaxBones + b; an unused
// slot has a zero axis and angle 0, i.e. the identity), padded to a multiple of 8 bones.
static_assert(kMaxBones < 256, "FastKinematics keeps bone indices (and kMaxBones, the identity) in 8 bits");
struct FastKinematics {
  std::size_t padded_bones = 0;                              // bone_count rounded up to 8
  alignas(64) std::array<float, 3 * kMaxBones> axis_x{};     // unit joint axes (float)
  alignas(64) std::array<float, 3 * kMaxBones> axis_y{};
  alignas(64) std::array<float, 3 * kMaxBones> axis_z{};
  std::array<std::uint16_t, kMaxDofs> dof_slot{};           // DOF i -> its slot
  std::array<double, kMaxDofs> dof_neutral{};               // DOF i's neutral value
  std::array<double, kMaxDofs> dof_lower{};                 // ... its limits
  std::array<double, kMaxDofs> dof_upper{};
  std::array<double, kMaxDofs> dof_return_time_ns{};        // ... its joint's stale return time (ns)
  std::array<std::uint8_t, kMaxDofs> dof_bone{};            // ... its joint's bone
  std::array<std::uint8_t, kMaxDofs> dof_hold{};            // ... 1: its joint's stale policy is hold
  alignas(64) std::array<double, kMaxBones> rest_w{};        // rest local rotation (double)
  alignas(64) std::array<double, kMaxBones> rest_x{};
  alignas(64) std::array<double, kMaxBones> rest_y{};
  alignas(64) std::array<double, kMaxBones> rest_z{};
  std::array<std::uint8_t, kMaxBones> parent{};              // kMaxBones for a root (the identity)
  // The rest offset v (rest_local_position) as x, y, z, 0 per bone, and 2 v permuted (z, x, y, 0)
  // and (y, z, x, 0) for the chain's cross product.
  alignas(64) std::array<double, 4 * kMaxBones> offset{};
  alignas(64) std::array<double, 4 * kMaxBones> offset2_zxy{};
  alignas(64) std::array<double, 4 * kMaxBones> offset2_yzx{};
  // The fast path's calibration constants, one cache line per channel (derived from
  // SkeletonModel::channels by build_skeleton_model and again by apply_calibration).
  struct alignas(64) Channel {
    double modulus = 0.0;     // unwrapping: counts per turn (absolute), 2^bits (incremental)
    double scale = 0.0;       // radians per count after the zero (per radian for kind angle)
    double zero = 0.0;        // the zero offset
    double tau = 0.0;         // lowpass: 1 / (2 pi cutoff); one_euro: 1 / (2 pi d_cutoff)
    double min_cutoff = 0.0;  // one_euro: 2 pi min_cutoff
    double beta = 0.0;        // one_euro: 2 pi beta
    double overflow_factor = 0.0;  // 2 pi (absolute, incremental), 1 (angle): see calibrate_fast
    ChannelKind kind = ChannelKind::absolute;
    FilterKind filter = FilterKind::none;
  };
  alignas(64) std::array<Channel, kMaxChannels> channel{};
};

struct SkeletonModel {
  // ---- bones, parent before child ----
  std::size_t bone_count = 0;
  std::array<std::int16_t, kMaxBones> parent{};          // -1 for a root
  std::array<glm::dquat, kMaxBones> rest_local_rotation{};  // relative to the parent's frame
  std::array<glm::dvec3, kMaxBones> rest_local_position{};  // centre in the parent's frame
  std::array<glm::dquat, kMaxBones> rest_world_rotation{};
  std::array<glm::dvec3, kMaxBones> rest_world_position{};
  std::array<glm::dmat4, kMaxBones> inverse_rest_world{};   // for skinning matrices
  std::array<std::int16_t, kMaxBones> joint_of_bone{};      // -1: rigid to its parent

  // ---- joints and DOFs ----
  std::size_t joint_count = 0;
  std::array<JointDef, kMaxJoints> joints{};
  std::size_t dof_count = 0;
  std::array<std::uint16_t, kMaxDofs> joint_of_dof{};

  // ---- channels and the channel -> DOF map ----
  std::size_t channel_count = 0;
  std::array<ChannelCalibration, kMaxChannels> channels{};
  std::size_t term_count = 0;
  std::array<TransmissionTerm, kMaxTransmissionTerms> terms{};  // sorted by dof

  // ---- the fast path's precomputed constants (build_skeleton_model fills them) ----
  FastKinematics fast;

  // ---- names (load time only, never touched by step) ----
  std::vector<std::string> bone_names;
  std::vector<std::string> channel_names;

  [[nodiscard]] std::optional<std::size_t> bone_index(std::string_view name) const;
  [[nodiscard]] std::optional<std::size_t> channel_index(std::string_view name) const;
};

// ---- load-time descriptions ----

struct BoneRest {
  std::string name;
  std::optional<std::string> parent;
  Frame frame;  // world frame of the bone at rest (from osteon::anatomy)
};

struct ChannelConfig {
  std::string name;
  ChannelCalibration calibration;
};

struct JointInput {
  std::string channel;
  std::size_t dof = 0;  // index within the joint
  double gain = 1.0;
};

struct JointConfig {
  std::string bone;
  JointType type = JointType::hinge;
  EulerSequence sequence = EulerSequence::zxy;  // ball joints
  std::vector<glm::dvec3> axes;                 // hinge: 1, universal: 2 (ball: from sequence)
  std::array<double, kMaxDofsPerJoint> neutral{};
  std::array<double, kMaxDofsPerJoint> lower{-1e9, -1e9, -1e9};
  std::array<double, kMaxDofsPerJoint> upper{1e9, 1e9, 1e9};
  StalePolicy stale = StalePolicy::hold;
  std::int64_t return_time_ns = 500'000'000;
  std::vector<JointInput> inputs;
};

struct RigConfig {
  std::string source;  // for messages
  std::vector<ChannelConfig> channels;
  std::vector<JointConfig> joints;
};

// The axes of an Euler sequence, as unit vectors of the bone's local frame.
[[nodiscard]] std::array<glm::dvec3, 3> sequence_axes(EulerSequence s) noexcept;

// Fills model.fast from the bones and joints (build_skeleton_model calls it; call it again
// after editing a model's bones or joints by hand). noexcept, no allocation.
void precompute_fast_kinematics(SkeletonModel& model) noexcept;

// Builds the model. Errors name the bone, joint or channel at fault.
[[nodiscard]] Result<SkeletonModel> build_skeleton_model(std::span<const BoneRest> bones, const RigConfig& rig);

// A copy of `model` with the zero offsets of `calibration` applied (unknown channels refused).
[[nodiscard]] Result<SkeletonModel> apply_calibration(const SkeletonModel& model, const CalibrationSet& calibration,
                                                      const std::string& source);

}  // namespace osteon
