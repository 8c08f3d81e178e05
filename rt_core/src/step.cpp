#include <osteon/rt_core/fast_math.hpp>
#include <osteon/rt_core/step.hpp>

#include "step_cycle.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace osteon {

#define OSTEON_DECLARE_STEP_VARIANT(ns)                                                                        \
  namespace ns {                                                                                              \
  StepStatus step(const SkeletonModel&, PoseState&, std::span<const Reading>, std::int64_t) noexcept; \
  void forward_kinematics(const SkeletonModel&, PoseState&) noexcept;                                        \
  }
OSTEON_DECLARE_STEP_VARIANT(step_fast_baseline)
#if OSTEON_STEP_AVX2
OSTEON_DECLARE_STEP_VARIANT(step_fast_avx2)
#endif
#undef OSTEON_DECLARE_STEP_VARIANT

namespace {

#if OSTEON_STEP_AVX2
bool cpu_has_avx2_fma() noexcept {
  __builtin_cpu_init();  // also when called before the constructors have run
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}
#endif

}  // namespace

std::span<const FastStepVariant> fast_step_variants() noexcept {
  static const std::array variants = {
#if OSTEON_STEP_AVX2
      FastStepVariant{"avx2-fma", cpu_has_avx2_fma(), &step_fast_avx2::step, &step_fast_avx2::forward_kinematics},
#endif
      FastStepVariant{"baseline", true, &step_fast_baseline::step, &step_fast_baseline::forward_kinematics},
  };
  return variants;
}

const FastStepVariant& fast_variant() noexcept {
  // The first supported entry (newest instruction set first), chosen once.
  static const FastStepVariant& chosen = *std::find_if(
      fast_step_variants().begin(), fast_step_variants().end(), [](const FastStepVariant& v) { return v.supported; });
  return chosen;
}

void precompute_fast_kinematics(SkeletonModel& m) noexcept {
  FastKinematics& f = m.fast;
  f = FastKinematics{};
  f.padded_bones = (m.bone_count + 7) / 8 * 8;
  for (std::size_t b = 0; b < kMaxBones; ++b) {
    const glm::dquat r = b < m.bone_count ? m.rest_local_rotation[b] : glm::dquat(1.0, 0.0, 0.0, 0.0);
    f.rest_w[b] = r.w;
    f.rest_x[b] = r.x;
    f.rest_y[b] = r.y;
    f.rest_z[b] = r.z;
    f.parent[b] = static_cast<std::uint8_t>(b < m.bone_count && m.parent[b] >= 0 ? static_cast<std::size_t>(m.parent[b]) : kMaxBones);
  }
  for (std::size_t j = 0; j < m.joint_count; ++j) {
    const JointDef& d = m.joints[j];
    for (std::size_t k = 0; k < d.dofs; ++k) {
      const std::size_t slot = k * kMaxBones + d.bone;
      f.axis_x[slot] = static_cast<float>(d.axes[k].x);
      f.axis_y[slot] = static_cast<float>(d.axes[k].y);
      f.axis_z[slot] = static_cast<float>(d.axes[k].z);
      f.dof_slot[d.first_dof + k] = static_cast<std::uint16_t>(slot);
      f.dof_neutral[d.first_dof + k] = d.neutral[k];
      f.dof_lower[d.first_dof + k] = d.lower[k];
      f.dof_upper[d.first_dof + k] = d.upper[k];
      f.dof_return_time_ns[d.first_dof + k] = static_cast<double>(d.return_time_ns);
      f.dof_bone[d.first_dof + k] = static_cast<std::uint8_t>(d.bone);
      f.dof_hold[d.first_dof + k] = d.stale == StalePolicy::hold ? 1 : 0;
    }
  }
  for (std::size_t b = 0; b < m.bone_count; ++b) {
    const glm::dvec3 v = m.rest_local_position[b];
    const double o[4] = {v.x, v.y, v.z, 0.0}, zxy[4] = {2.0 * v.z, 2.0 * v.x, 2.0 * v.y, 0.0},
                 yzx[4] = {2.0 * v.y, 2.0 * v.z, 2.0 * v.x, 0.0};
    std::copy_n(o, 4, &f.offset[4 * b]);
    std::copy_n(zxy, 4, &f.offset2_zxy[4 * b]);
    std::copy_n(yzx, 4, &f.offset2_yzx[4 * b]);
  }
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  for (std::size_t c = 0; c < m.channel_count; ++c) {
    const ChannelCalibration& cal = m.channels[c];
    FastKinematics::Channel& fc = f.channel[c];
    switch (cal.kind) {
      case ChannelKind::absolute:
        fc.modulus = cal.counts_per_rev;
        fc.scale = cal.direction * kTwoPi / (cal.counts_per_rev * cal.gear_ratio);
        break;
      case ChannelKind::incremental:
        fc.modulus = std::ldexp(1.0, static_cast<int>(cal.counter_bits));
        fc.scale = cal.direction * kTwoPi / (cal.counts_per_rev * cal.gear_ratio);
        break;
      case ChannelKind::angle:
        fc.modulus = 0.0;  // not unwrapped
        fc.scale = cal.direction / cal.gear_ratio;
        break;
    }
    const FilterConfig& flt = cal.filter;
    fc.zero = cal.zero_offset;
    fc.tau = flt.kind == FilterKind::lowpass    ? 1.0 / (kTwoPi * flt.cutoff_hz)
             : flt.kind == FilterKind::one_euro ? 1.0 / (kTwoPi * flt.d_cutoff_hz)
                                                : 0.0;
    fc.min_cutoff = kTwoPi * flt.min_cutoff_hz;
    fc.beta = kTwoPi * flt.beta;
    fc.overflow_factor = cal.kind == ChannelKind::angle ? 1.0 : kTwoPi;
    fc.kind = cal.kind;
    fc.filter = flt.kind;
  }
}


const char* step_path_name(StepPath path) noexcept { return path == StepPath::reference ? "reference" : "fast"; }

bool parse_step_path(std::string_view name, StepPath& out) noexcept {
  if (name == "fast") out = StepPath::fast;
  else if (name == "reference") out = StepPath::reference;
  else return false;
  return true;
}

bool parse_pose_output(std::string_view name, PoseOutputs& out) noexcept {
  if (name == "world_pose") out = kOutputWorldPose;
  else if (name == "matrices") out = kOutputMatrices;
  else if (name == "skinning_matrix") out = kOutputSkinningMatrix;
  else if (name == "dual_quaternion") out = kOutputDualQuaternion;
  else if (name == "angular_velocity") out = kOutputAngularVelocity;
  else return false;
  return true;
}

void PoseState::reset(const SkeletonModel& model) noexcept {
  channels.fill(ChannelState{});
  for (std::size_t j = 0; j < model.joint_count; ++j) {
    const JointDef& d = model.joints[j];
    for (std::size_t k = 0; k < d.dofs; ++k) {
      dof[d.first_dof + k] = d.neutral[k];
      dof_last_good[d.first_dof + k] = d.neutral[k];
      dof_stale_from[d.first_dof + k] = d.neutral[k];
      dof_stale_since[d.first_dof + k] = 0;
      dof_stale[d.first_dof + k] = 0;
    }
  }
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const PoseOutputs outs = options.outputs;
  for (std::size_t b = 0; b < model.bone_count; ++b) {
    BonePose& p = bones[b];
    p = BonePose{};
    p.position = model.rest_world_position[b];
    p.orientation = model.rest_world_rotation[b];
    p.rotation = glm::mat3_cast(p.orientation);
    p.transform = glm::dmat4(p.rotation);
    p.transform[3] = glm::dvec4(p.position, 1.0);
    // Outputs not requested: NaN, never written by step.
    // (every element: glm::dmat4(x) would be a diagonal matrix)
    const glm::dvec3 nan3(kNaN);
    const glm::dvec4 nan4(kNaN);
    if ((outs & kOutputMatrices) == 0) {
      p.rotation = glm::dmat3(nan3, nan3, nan3);
      p.transform = glm::dmat4(nan4, nan4, nan4, nan4);
    }
    if ((outs & kOutputSkinningMatrix) == 0) p.skinning = glm::dmat4(nan4, nan4, nan4, nan4);
    if ((outs & kOutputDualQuaternion) == 0) {
      p.skin_real = glm::dquat(kNaN, kNaN, kNaN, kNaN);
      p.skin_dual = glm::dquat(kNaN, kNaN, kNaN, kNaN);
    }
    if ((outs & kOutputAngularVelocity) == 0) p.angular_velocity = glm::dvec3(kNaN);
    local_rotation[b] = model.rest_local_rotation[b];
    previous_orientation[b] = p.orientation;
  }
  fast_half_angle.fill(0.0f);
  fast_joint.fill(0.0f);
  fast_world.fill(0.0);
  for (std::size_t b = 0; b <= kMaxBones; ++b) fast_world[4 * b + 3] = 1.0;
  fast_position.fill(0.0);
  counters = StepCounters{};
  last_step_ns = 0;
  first = true;
}

glm::dquat joint_rotation(const JointDef& d, const double* q) noexcept {
  glm::dquat r(1.0, 0.0, 0.0, 0.0);
  for (std::size_t k = 0; k < d.dofs; ++k) {
    double s = 0.0, c = 1.0;
    sincos_fast(0.5 * (q[k] - d.neutral[k]), s, c);
    const glm::dvec3 a = d.axes[k] * s;
    r = r * glm::dquat(c, a.x, a.y, a.z);  // intrinsic: each rotation about the rotated axes
  }
  return r;
}

namespace {

// R in the basis (a1, a2, a1 x a2), as a row-major 3x3.
void in_basis(const glm::dquat& r, const glm::dvec3& a1, const glm::dvec3& a2, double m[3][3]) noexcept {
  const glm::dvec3 a3 = glm::cross(a1, a2);
  const glm::dmat3 b(a1, a2, a3);
  const glm::dmat3 rp = glm::transpose(b) * glm::mat3_cast(r) * b;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m[i][j] = rp[j][i];  // glm is column-major
}

}  // namespace

std::array<double, 3> joint_angles(const JointDef& d, const glm::dquat& r) noexcept {
  std::array<double, 3> q{0.0, 0.0, 0.0};
  if (d.dofs == 1) {
    const double v = glm::dot(glm::dvec3(r.x, r.y, r.z), d.axes[0]);
    double a = 2.0 * std::atan2(v, r.w);
    if (a > std::numbers::pi) a -= 2.0 * std::numbers::pi;
    if (a <= -std::numbers::pi) a += 2.0 * std::numbers::pi;
    q[0] = a + d.neutral[0];
    return q;
  }
  const bool proper = d.dofs == 3 && d.axes[0] == d.axes[2];
  double m[3][3];
  in_basis(r, d.axes[0], d.axes[1], m);
  if (proper) {  // R = Rx(a) Ry(b) Rx(c) in the basis
    q[1] = std::acos(std::clamp(m[0][0], -1.0, 1.0));
    q[0] = std::atan2(m[1][0], -m[2][0]);
    q[2] = std::atan2(m[0][1], m[0][2]);
  } else {  // R = Rx(a) Ry(b) Rz(c) in the basis (a1, a2, a1 x a2)
    q[1] = std::asin(std::clamp(m[0][2], -1.0, 1.0));
    q[0] = std::atan2(-m[1][2], m[2][2]);
    q[2] = std::atan2(-m[0][1], m[0][0]);
    // The third axis may be -(a1 x a2) (a left-handed sequence such as x, z, y).
    if (d.dofs == 3 && glm::dot(glm::cross(d.axes[0], d.axes[1]), d.axes[2]) < 0.0) q[2] = -q[2];
  }
  for (std::size_t k = 0; k < d.dofs; ++k) q[k] += d.neutral[k];
  return q;
}


void forward_kinematics(const SkeletonModel& model, PoseState& st) noexcept {
  if (st.options.path == StepPath::reference)
    forward_kinematics_reference(model, st);
  else
    forward_kinematics_fast(model, st);
}

void forward_kinematics_fast(const SkeletonModel& model, PoseState& st) noexcept {
  fast_variant().forward_kinematics(model, st);
}

void forward_kinematics_reference(const SkeletonModel& model, PoseState& st) noexcept {
  for (std::size_t b = 0; b < model.bone_count; ++b) {
    glm::dquat local = model.rest_local_rotation[b];
    const int j = model.joint_of_bone[b];
    if (j >= 0) {
      const JointDef& d = model.joints[static_cast<std::size_t>(j)];
      local = local * joint_rotation(d, &st.dof[d.first_dof]);
    }
    st.local_rotation[b] = local;
    BonePose& p = st.bones[b];
    st.previous_orientation[b] = p.orientation;
    const int parent = model.parent[b];
    glm::dquat world;
    if (parent < 0) {
      world = local;
      p.position = model.rest_local_position[b];
    } else {
      const BonePose& pp = st.bones[static_cast<std::size_t>(parent)];
      world = pp.orientation * local;
      p.position = pp.position + pp.orientation * model.rest_local_position[b];
    }
    // Renormalise every cycle: products of unit quaternions stay unit to rounding only.
    const double n2 = glm::dot(world, world);
    world *= (3.0 - n2) * 0.5;  // one Newton step of 1/sqrt(n2), exact to 1e-16 near 1
    if (world.w < 0.0) world = -world;
    p.orientation = world;
  }
}

namespace {

template <bool kMatrix, bool kDualQuaternion>
void skinning_outputs(const SkeletonModel& model, PoseState& st) noexcept {
  for (std::size_t b = 0; b < model.bone_count; ++b) {
    BonePose& p = st.bones[b];
    // Skinning: current world * inverse rest world = rotation q_s and translation t_s.
    const glm::dquat qs = p.orientation * glm::conjugate(model.rest_world_rotation[b]);
    const glm::dvec3 ts = p.position - qs * model.rest_world_position[b];
    if constexpr (kMatrix) {
      const glm::dmat3 rs = glm::mat3_cast(qs);
      p.skinning[0] = glm::dvec4(rs[0], 0.0);
      p.skinning[1] = glm::dvec4(rs[1], 0.0);
      p.skinning[2] = glm::dvec4(rs[2], 0.0);
      p.skinning[3] = glm::dvec4(ts, 1.0);
    }
    if constexpr (kDualQuaternion) {
      p.skin_real = qs;
      p.skin_dual = glm::dquat(0.0, 0.5 * ts.x, 0.5 * ts.y, 0.5 * ts.z) * qs;
    }
  }
}

}  // namespace

// Each requested output is its own loop; the selection is tested once per cycle.
void compute_outputs(const SkeletonModel& model, PoseState& st, double dt) noexcept {
  const PoseOutputs outs = st.options.outputs;
  if ((outs & kOutputMatrices) != 0) {
    for (std::size_t b = 0; b < model.bone_count; ++b) {
      BonePose& p = st.bones[b];
      p.rotation = glm::mat3_cast(p.orientation);
      p.transform[0] = glm::dvec4(p.rotation[0], 0.0);
      p.transform[1] = glm::dvec4(p.rotation[1], 0.0);
      p.transform[2] = glm::dvec4(p.rotation[2], 0.0);
      p.transform[3] = glm::dvec4(p.position, 1.0);
    }
  }
  const bool skin_matrix = (outs & kOutputSkinningMatrix) != 0, skin_dq = (outs & kOutputDualQuaternion) != 0;
  if (skin_matrix && skin_dq) skinning_outputs<true, true>(model, st);
  else if (skin_matrix) skinning_outputs<true, false>(model, st);
  else if (skin_dq) skinning_outputs<false, true>(model, st);
  if ((outs & kOutputAngularVelocity) != 0) {
    if (!(dt > 0.0)) {
      for (std::size_t b = 0; b < model.bone_count; ++b) st.bones[b].angular_velocity = glm::dvec3(0.0);
      return;
    }
    // Angular velocity from the last two cycles: dq = q * conj(q_prev) = [cos(a/2), sin(a/2) n].
    for (std::size_t b = 0; b < model.bone_count; ++b) {
      BonePose& p = st.bones[b];
      glm::dquat dq = p.orientation * glm::conjugate(st.previous_orientation[b]);
      if (dq.w < 0.0) dq = -dq;
      const glm::dvec3 v(dq.x, dq.y, dq.z);
      const double s2 = glm::dot(v, v);
      double k;  // angle / sin(angle / 2)
      if (s2 < 1e-4) {
        k = 2.0 * (1.0 + s2 / 6.0 + 3.0 * s2 * s2 / 40.0);  // 2 asin(s)/s, series
      } else {
        const double s = std::sqrt(s2);
        k = 2.0 * std::atan2(s, dq.w) / s;
      }
      p.angular_velocity = v * (k / dt);
    }
  }
}

StepStatus step_reference(const SkeletonModel& model, PoseState& st, std::span<const Reading> readings,
                          std::int64_t now_ns) noexcept {
  return run_step(
      model, st, readings, now_ns,
      [&model](std::size_t c, ChannelState& cs, double raw, std::int64_t t) noexcept {
        calibrate_reading(model.channels[c], cs, raw, t);
      },
      [](const SkeletonModel& m, PoseState& s) noexcept { forward_kinematics_reference(m, s); });
}

StepStatus step(const SkeletonModel& model, PoseState& st, std::span<const Reading> readings, std::int64_t now_ns) noexcept {
  if (st.options.path == StepPath::reference) return step_reference(model, st, readings, now_ns);
  return fast_variant().step(model, st, readings, now_ns);
}

}  // namespace osteon
