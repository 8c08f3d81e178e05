// The fast path of forward kinematics (StepPath::fast; see step.hpp for the precision).
//
// Four passes, each a plain loop over structure-of-arrays buffers:
//  1. per DOF (double): the half angle 0.5 * (q - neutral), reduced modulo pi, to float;
//     scattered into the bone's DOF slot (slots of unused DOFs stay 0: the identity);
//  2. per bone (float, vectorised: 4 lanes with SSE2 on x86-64 and NEON on aarch64): the joint
//     rotation R(a1, q1) R(a2, q2) R(a3, q3) from a branch-free polynomial sin/cos;
//  3. per bone (double, vectorised 2 lanes): the joint rotation renormalised (two Newton steps,
//     its norm exact to 1e-16 whatever float's rounding did) and composed after the rest local
//     rotation;
//  4. per bone in hierarchy order (double, scalar: each bone waits for its parent): world
//     orientation and position; then the output pass renormalises (one Newton step) and writes
//     the world pose with w >= 0.
// Plain loops the vectoriser takes (GCC 12 at -O3, checked with -fopt-info-vec: passes 1-3 are
// vectorised on x86-64 and aarch64); armhf (VFPv3-D16, no NEON) runs the same loops scalar.
//
// The calibration of each reading uses the model's precomputed per-channel constants (radians
// per count, the unwrapping modulus, the filters' time constants) and keeps its results in
// locals until they are known to be finite, instead of the reference's divisions, ldexp and
// saved copy of the channel state; its results equal the reference's to rounding.
//
// This file is compiled once per instruction set (OSTEON_STEP_VARIANT names the namespace:
// step_fast_baseline, and step_fast_avx2 through step_fast_avx2.cpp with -mavx2 -mfma on x86-64);
// step.cpp chooses one when the library is first used. Everything it defines is in that
// namespace or has internal linkage (see step_cycle.hpp).
#include <osteon/rt_core/fast_math.hpp>
#include <osteon/rt_core/step.hpp>

#include "step_cycle.hpp"

#ifndef OSTEON_STEP_VARIANT
#define OSTEON_STEP_VARIANT step_fast_baseline
#endif

namespace osteon::OSTEON_STEP_VARIANT {

namespace {

// q = q * (c, u): a quaternion times the rotation (cos, sin * axis) of one DOF.
inline void mul_axis(float& w, float& x, float& y, float& z, float c, float ux, float uy, float uz) noexcept {
  const float nw = w * c - x * ux - y * uy - z * uz;
  const float nx = w * ux + x * c + y * uz - z * uy;
  const float ny = w * uy - x * uz + y * c + z * ux;
  const float nz = w * uz + x * uy - y * ux + z * c;
  w = nw;
  x = nx;
  y = ny;
  z = nz;
}

}  // namespace

namespace {

// Each pass is a function of its own: GCC honours __restrict on parameters (on local pointers
// it does not, and the alias checks of pass 2 exceed its limit, leaving the loop scalar).

// 1. Half angles 0.5 * (q - neutral), reduced modulo pi, in float.
void reduce_pass(const double* __restrict q, const double* __restrict neutral, float* __restrict out,
                 std::size_t dofs) noexcept {
  for (std::size_t i = 0; i < dofs; ++i) out[i] = static_cast<float>(reduce_mod_pi(0.5 * (q[i] - neutral[i])));
}

// 2. Joint rotations in float: (c0, s0 a0) * (c1, s1 a1) * (c2, s2 a2).
void joint_pass(const float* __restrict h, const float* __restrict ax, const float* __restrict ay,
                const float* __restrict az, float* __restrict jw, float* __restrict jx, float* __restrict jy,
                float* __restrict jz, std::size_t n) noexcept {
  for (std::size_t b = 0; b < n; ++b) {
    float s = 0.0f, c = 1.0f;
    sincos_halfpi_f(h[b], s, c);
    float w = c, x = s * ax[b], y = s * ay[b], z = s * az[b];
    // Slots 1 and 2, written out.
    sincos_halfpi_f(h[kMaxBones + b], s, c);
    mul_axis(w, x, y, z, c, s * ax[kMaxBones + b], s * ay[kMaxBones + b], s * az[kMaxBones + b]);
    sincos_halfpi_f(h[2 * kMaxBones + b], s, c);
    mul_axis(w, x, y, z, c, s * ax[2 * kMaxBones + b], s * ay[2 * kMaxBones + b], s * az[2 * kMaxBones + b]);
    jw[b] = w;
    jx[b] = x;
    jy[b] = y;
    jz[b] = z;
  }
}

// 3. Renormalised in double, after the rest local rotation.
void local_pass(const float* __restrict jw, const float* __restrict jx, const float* __restrict jy,
                const float* __restrict jz, const double* __restrict rw, const double* __restrict rx,
                const double* __restrict ry, const double* __restrict rz, double* __restrict lw,
                double* __restrict lx, double* __restrict ly, double* __restrict lz, std::size_t n) noexcept {
  for (std::size_t b = 0; b < n; ++b) {
    double w = static_cast<double>(jw[b]), x = static_cast<double>(jx[b]), y = static_cast<double>(jy[b]),
           z = static_cast<double>(jz[b]);
    for (int k = 0; k < 2; ++k) {  // |norm - 1| <= 3e-7 -> 4e-14 -> below 1e-16
      const double g = 1.5 - 0.5 * (w * w + x * x + y * y + z * z);
      w *= g;
      x *= g;
      y *= g;
      z *= g;
    }
    const double aw = rw[b], ax = rx[b], ay = ry[b], az = rz[b];
    lw[b] = aw * w - ax * x - ay * y - az * z;
    lx[b] = aw * x + ax * w + ay * z - az * y;
    ly[b] = aw * y - ax * z + ay * w + az * x;
    lz[b] = aw * z + ax * y - ay * x + az * w;
  }
}

}  // namespace

void forward_kinematics(const SkeletonModel& model, PoseState& st) noexcept {
  const FastKinematics& f = model.fast;
  const std::size_t n = f.padded_bones;
  alignas(64) std::array<float, kMaxDofs> reduced;
  reduce_pass(st.dof.data(), f.dof_neutral.data(), reduced.data(), model.dof_count);
  for (std::size_t i = 0; i < model.dof_count; ++i) st.fast_half_angle[f.dof_slot[i]] = reduced[i];
  float* j = st.fast_joint.data();
  joint_pass(st.fast_half_angle.data(), f.axis_x.data(), f.axis_y.data(), f.axis_z.data(), j, j + kMaxBones,
             j + 2 * kMaxBones, j + 3 * kMaxBones, n);
  double* l = st.fast_local.data();
  local_pass(j, j + kMaxBones, j + 2 * kMaxBones, j + 3 * kMaxBones, f.rest_w.data(), f.rest_x.data(), f.rest_y.data(),
             f.rest_z.data(), l, l + kMaxBones, l + 2 * kMaxBones, l + 3 * kMaxBones, n);

  // 4. The chain, in double, parent before child (index kMaxBones: the identity), and in the
  // same loop the output: renormalised (one Newton step of 1/sqrt; the chain's own norm stays
  // within 1e-15 of 1, as its factors are unit to 1e-16) with w >= 0. Written out rather than
  // with GLM's operators: the loop is the serial part of the path.
  const double* lw = st.fast_local.data();
  const double* lx = lw + kMaxBones;
  const double* ly = lw + 2 * kMaxBones;
  const double* lz = lw + 3 * kMaxBones;
  st.fast_world[kMaxBones] = glm::dquat(1.0, 0.0, 0.0, 0.0);
  st.fast_position[kMaxBones] = glm::dvec3(0.0);
  if ((st.options.outputs & kOutputAngularVelocity) != 0)  // once per cycle, outside the bone loop
    for (std::size_t b = 0; b < model.bone_count; ++b) st.previous_orientation[b] = st.bones[b].orientation;
  const std::size_t bones = model.bone_count;
  for (std::size_t b = 0; b < bones; ++b) {
    const std::size_t p = f.parent[b];
    const glm::dquat& pq = st.fast_world[p];
    const glm::dvec3& pp = st.fast_position[p];
    const double pw = pq.w, px = pq.x, py = pq.y, pz = pq.z;
    const double aw = lw[b], ax = lx[b], ay = ly[b], az = lz[b];
    const double w = pw * aw - px * ax - py * ay - pz * az;
    const double x = pw * ax + px * aw + py * az - pz * ay;
    const double y = pw * ay - px * az + py * aw + pz * ax;
    const double z = pw * az + px * ay - py * ax + pz * aw;
    // Position: parent + parent's rotation of the rest offset (v + w t + u x t, t = 2 u x v).
    const glm::dvec3& v = model.rest_local_position[b];
    const double tx = 2.0 * (py * v.z - pz * v.y), ty = 2.0 * (pz * v.x - px * v.z), tz = 2.0 * (px * v.y - py * v.x);
    const double qx = pp.x + v.x + pw * tx + (py * tz - pz * ty);
    const double qy = pp.y + v.y + pw * ty + (pz * tx - px * tz);
    const double qz = pp.z + v.z + pw * tz + (px * ty - py * tx);
    st.fast_world[b] = glm::dquat(w, x, y, z);
    st.fast_position[b] = glm::dvec3(qx, qy, qz);
    double g = (3.0 - (w * w + x * x + y * y + z * z)) * 0.5;
    g = w < 0.0 ? -g : g;
    BonePose& out = st.bones[b];
    out.orientation = glm::dquat(g * w, g * x, g * y, g * z);
    out.position = glm::dvec3(qx, qy, qz);
    st.local_rotation[b] = glm::dquat(aw, ax, ay, az);
  }
}

namespace {

// Wraps d into [-m/2, m/2) (as the reference does).
inline double wrap_half(double d, double m) noexcept { return d - m * std::floor(d / m + 0.5); }

// One reading of channel c (the reference: calibrate_reading in calibration.cpp).
inline void calibrate_fast(const SkeletonModel& model, std::size_t c, ChannelState& s, double raw,
                           std::int64_t t_ns) noexcept {
  const ChannelCalibration& cal = model.channels[c];
  const FastKinematics& f = model.fast;
  const bool first = !s.seen;
  const double zero = cal.zero_offset;
  double u = raw;  // kind angle: the raw value itself
  std::uint32_t rollovers = s.rollovers;
  if (cal.kind != ChannelKind::angle) {
    const double m = f.ch_modulus[c];
    if (first) {
      if (cal.kind == ChannelKind::absolute) {
        const double d = raw - zero;
        u = zero + (d >= 0.5 * m || d < -0.5 * m ? wrap_half(d, m) : d);
      }
    } else {
      double d = raw - s.last_raw;
      if (d >= 0.5 * m || d < -0.5 * m) {
        d = wrap_half(d, m);
        ++rollovers;
      }
      u = s.unwrapped + d;
    }
  }
  const double angle = (u - zero) * f.ch_scale[c];
  double filtered = s.filtered;
  double speed = s.speed;
  const double dt = static_cast<double>(t_ns - s.last_ns) * 1e-9;
  if (first || cal.filter.kind == FilterKind::none) {
    filtered = angle;
    speed = 0.0;
  } else if (dt > 0.0) {
    if (cal.filter.kind == FilterKind::lowpass) {
      filtered += dt / (dt + f.ch_tau[c]) * (angle - filtered);
    } else {  // One Euro: the speed's low-pass, then the value's at a cutoff rising with it
      speed += dt / (dt + f.ch_tau[c]) * ((angle - filtered) / dt - speed);
      const double k = (f.ch_min_cutoff[c] + f.ch_beta[c] * std::abs(speed)) * dt;  // 2 pi cutoff dt
      filtered += k / (k + 1.0) * (angle - filtered);
    }
  }
  // Not finite (an absurd but finite raw value overflowed): a fault, the state unchanged.
  if (!std::isfinite(u) || !std::isfinite(angle) || !std::isfinite(filtered) || !std::isfinite(speed)) {
    s.faulted = true;
    return;
  }
  s.unwrapped = u;
  s.angle = angle;
  s.filtered = filtered;
  s.speed = speed;
  s.rollovers = rollovers;
  s.last_raw = raw;
  s.last_ns = t_ns;
  s.seen = true;
  s.faulted = false;
}

}  // namespace

StepStatus step(const SkeletonModel& model, PoseState& st, std::span<const Reading> readings, std::int64_t now_ns) noexcept {
  return run_step(
      model, st, readings, now_ns,
      [&model](std::size_t c, ChannelState& cs, double raw, std::int64_t t) noexcept { calibrate_fast(model, c, cs, raw, t); },
      [](const SkeletonModel& m, PoseState& s) noexcept { OSTEON_STEP_VARIANT::forward_kinematics(m, s); });
}

}  // namespace osteon::OSTEON_STEP_VARIANT
