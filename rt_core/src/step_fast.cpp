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

#include <cstddef>
#include <limits>
#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#endif

#ifndef OSTEON_STEP_VARIANT
#define OSTEON_STEP_VARIANT step_fast_baseline
#endif

namespace osteon::OSTEON_STEP_VARIANT {

// The chain and the local rotations are written through double pointers into glm's storage.
static_assert(sizeof(glm::dquat) == 4 * sizeof(double) && offsetof(glm::dquat, x) == 0 &&
              offsetof(glm::dquat, w) == 3 * sizeof(double));
static_assert(sizeof(glm::dvec3) == 3 * sizeof(double) && offsetof(BonePose, orientation) == sizeof(glm::dvec3));

namespace {

// Each pass is a function of its own: GCC honours __restrict on parameters (on local pointers
// it does not, and the alias checks of pass 2 exceed its limit, leaving the loop scalar).

// 1. Half angles 0.5 * (q - neutral), reduced modulo pi, in float.
void reduce_pass(const double* __restrict q, const double* __restrict neutral, float* __restrict out,
                 std::size_t dofs) noexcept {
  for (std::size_t i = 0; i < dofs; ++i) out[i] = static_cast<float>(reduce_mod_pi(0.5 * (q[i] - neutral[i])));
}

// 2. Joint rotations in float (start_halfangle, mul_halfangle: fast_math.hpp).
void joint_pass(const float* __restrict h, const float* __restrict ax, const float* __restrict ay,
                const float* __restrict az, float* __restrict jw, float* __restrict jx, float* __restrict jy,
                float* __restrict jz, std::size_t n) noexcept {
  for (std::size_t b = 0; b < n; ++b) {
    float w, x, y, z;
    start_halfangle(w, x, y, z, h[b], ax[b], ay[b], az[b]);
    mul_halfangle(w, x, y, z, h[kMaxBones + b], ax[kMaxBones + b], ay[kMaxBones + b], az[kMaxBones + b]);
    mul_halfangle(w, x, y, z, h[2 * kMaxBones + b], ax[2 * kMaxBones + b], ay[2 * kMaxBones + b], az[2 * kMaxBones + b]);
    jw[b] = w;
    jx[b] = x;
    jy[b] = y;
    jz[b] = z;
  }
}

// 3. Renormalised in double, after the rest local rotation; written as the bones' local
// rotations (glm::dquat's memory order: x, y, z, w).
void local_pass(const float* __restrict jw, const float* __restrict jx, const float* __restrict jy,
                const float* __restrict jz, const double* __restrict rw, const double* __restrict rx,
                const double* __restrict ry, const double* __restrict rz, double* __restrict local,
                std::size_t n) noexcept {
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
    local[4 * b + 3] = aw * w - ax * x - ay * y - az * z;
    local[4 * b + 0] = aw * x + ax * w + ay * z - az * y;
    local[4 * b + 1] = aw * y - ax * z + ay * w + az * x;
    local[4 * b + 2] = aw * z + ax * y - ay * x + az * w;
  }
}

#if defined(__AVX2__) && defined(__FMA__)
// 4. The chain with AVX2 + FMA: a quaternion (x, y, z, w) or a position (x, y, z, 0) per
// 256-bit register. World orientation q = p * a (p: the parent's, a: the local rotation) as
// aw p + ax (p i) + ay (p j) + az (p k), each product a permutation of p with signs; the
// position as the scalar code has it (v + w t + u x t, t = 2 u x v), the cross products by
// permutation, the rest offset's permutations precomputed.
void chain(const FastKinematics& f, std::size_t bones, const double* __restrict local, double* __restrict wq,
           double* __restrict wp, BonePose* __restrict out) noexcept {
  const __m256d s_i = _mm256_setr_pd(1.0, 1.0, -1.0, -1.0);
  const __m256d s_j = _mm256_setr_pd(-1.0, 1.0, 1.0, -1.0);
  const __m256d s_k = _mm256_setr_pd(1.0, -1.0, 1.0, -1.0);
  const __m256d sign = _mm256_set1_pd(-0.0);
  const __m256d zero = _mm256_setzero_pd();
  const __m256d half = _mm256_set1_pd(0.5), one_half = _mm256_set1_pd(1.5);
  for (std::size_t b = 0; b < bones; ++b) {
    const std::size_t p = f.parent[b];
    const __m256d pq = _mm256_load_pd(wq + 4 * p);
    const __m256d pp = _mm256_load_pd(wp + 4 * p);
    const double* a = local + 4 * b;
    __m256d q = _mm256_mul_pd(_mm256_broadcast_sd(a + 3), pq);
    q = _mm256_fmadd_pd(_mm256_permute4x64_pd(pq, _MM_SHUFFLE(0, 1, 2, 3)), _mm256_mul_pd(_mm256_broadcast_sd(a), s_i), q);
    q = _mm256_fmadd_pd(_mm256_permute4x64_pd(pq, _MM_SHUFFLE(1, 0, 3, 2)), _mm256_mul_pd(_mm256_broadcast_sd(a + 1), s_j), q);
    q = _mm256_fmadd_pd(_mm256_permute_pd(pq, 0b0101), _mm256_mul_pd(_mm256_broadcast_sd(a + 2), s_k), q);
    const __m256d u_yzx = _mm256_permute4x64_pd(pq, _MM_SHUFFLE(3, 0, 2, 1));
    const __m256d u_zxy = _mm256_permute4x64_pd(pq, _MM_SHUFFLE(3, 1, 0, 2));
    const __m256d t = _mm256_fmsub_pd(u_yzx, _mm256_load_pd(&f.offset2_zxy[4 * b]),
                                      _mm256_mul_pd(u_zxy, _mm256_load_pd(&f.offset2_yzx[4 * b])));
    const __m256d uxt = _mm256_fmsub_pd(u_yzx, _mm256_permute4x64_pd(t, _MM_SHUFFLE(3, 1, 0, 2)),
                                        _mm256_mul_pd(u_zxy, _mm256_permute4x64_pd(t, _MM_SHUFFLE(3, 0, 2, 1))));
    const __m256d pw = _mm256_permute4x64_pd(pq, _MM_SHUFFLE(3, 3, 3, 3));
    const __m256d pos = _mm256_add_pd(_mm256_fmadd_pd(pw, t, _mm256_add_pd(pp, _mm256_load_pd(&f.offset[4 * b]))), uxt);
    _mm256_store_pd(wq + 4 * b, q);
    _mm256_store_pd(wp + 4 * b, pos);
    // The output: one Newton step of 1 / |q| (|q| is within 1e-15 of 1), and w >= 0.
    const __m256d sq = _mm256_mul_pd(q, q);
    const __m128d h = _mm_add_pd(_mm256_castpd256_pd128(sq), _mm256_extractf128_pd(sq, 1));
    const __m256d n2 = _mm256_broadcastsd_pd(_mm_add_sd(h, _mm_unpackhi_pd(h, h)));
    __m256d g = _mm256_fnmadd_pd(half, n2, one_half);
    const __m256d qw = _mm256_permute4x64_pd(q, _MM_SHUFFLE(3, 3, 3, 3));
    g = _mm256_xor_pd(g, _mm256_and_pd(_mm256_cmp_pd(qw, zero, _CMP_LT_OQ), sign));
    BonePose& o = out[b];
    _mm256_storeu_pd(&o.orientation.x, _mm256_mul_pd(q, g));
    _mm_storeu_pd(&o.position.x, _mm256_castpd256_pd128(pos));
    _mm_store_sd(&o.position.z, _mm256_extractf128_pd(pos, 1));
  }
}
#else
// 4. The chain, in double, scalar; the output renormalised (one Newton step of 1 / |q|: the
// chain's own norm stays within 1e-15 of 1, as its factors are unit to 1e-16) with w >= 0.
void chain(const FastKinematics& f, std::size_t bones, const double* __restrict local, double* __restrict wq,
           double* __restrict wp, BonePose* __restrict out) noexcept {
  for (std::size_t b = 0; b < bones; ++b) {
    const std::size_t p = f.parent[b];
    const double px = wq[4 * p], py = wq[4 * p + 1], pz = wq[4 * p + 2], pw = wq[4 * p + 3];
    const double ax = local[4 * b], ay = local[4 * b + 1], az = local[4 * b + 2], aw = local[4 * b + 3];
    const double w = pw * aw - px * ax - py * ay - pz * az;
    const double x = pw * ax + px * aw + py * az - pz * ay;
    const double y = pw * ay - px * az + py * aw + pz * ax;
    const double z = pw * az + px * ay - py * ax + pz * aw;
    // Position: parent + parent's rotation of the rest offset (v + w t + u x t, t = 2 u x v).
    const double* v = &f.offset[4 * b];
    const double tx = 2.0 * (py * v[2] - pz * v[1]), ty = 2.0 * (pz * v[0] - px * v[2]), tz = 2.0 * (px * v[1] - py * v[0]);
    const double qx = wp[4 * p] + v[0] + pw * tx + (py * tz - pz * ty);
    const double qy = wp[4 * p + 1] + v[1] + pw * ty + (pz * tx - px * tz);
    const double qz = wp[4 * p + 2] + v[2] + pw * tz + (px * ty - py * tx);
    wq[4 * b] = x;
    wq[4 * b + 1] = y;
    wq[4 * b + 2] = z;
    wq[4 * b + 3] = w;
    wp[4 * b] = qx;
    wp[4 * b + 1] = qy;
    wp[4 * b + 2] = qz;
    double g = (3.0 - (w * w + x * x + y * y + z * z)) * 0.5;
    g = w < 0.0 ? -g : g;
    BonePose& o = out[b];
    o.orientation = glm::dquat(g * w, g * x, g * y, g * z);
    o.position = glm::dvec3(qx, qy, qz);
  }
}
#endif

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
  double* local = &st.local_rotation[0].x;  // glm::dquat: x, y, z, w
  local_pass(j, j + kMaxBones, j + 2 * kMaxBones, j + 3 * kMaxBones, f.rest_w.data(), f.rest_x.data(), f.rest_y.data(),
             f.rest_z.data(), local, n);
  if ((st.options.outputs & kOutputAngularVelocity) != 0)  // once per cycle, outside the bone loop
    for (std::size_t b = 0; b < model.bone_count; ++b) st.previous_orientation[b] = st.bones[b].orientation;
  // Index kMaxBones of the world arrays: the identity, the parent of a root.
  double* wq = st.fast_world.data();
  double* wp = st.fast_position.data();
  wq[4 * kMaxBones] = wq[4 * kMaxBones + 1] = wq[4 * kMaxBones + 2] = 0.0;
  wq[4 * kMaxBones + 3] = 1.0;
  wp[4 * kMaxBones] = wp[4 * kMaxBones + 1] = wp[4 * kMaxBones + 2] = wp[4 * kMaxBones + 3] = 0.0;
  chain(f, model.bone_count, local, wq, wp, st.bones.data());
}

namespace {

// Wraps d into [-m/2, m/2) (as the reference does).
inline double wrap_half(double d, double m) noexcept { return d - m * std::floor(d / m + 0.5); }

// One reading of channel c (the reference: calibrate_reading in calibration.cpp).
inline void calibrate_fast(const FastKinematics::Channel& f, ChannelState& s, double raw, std::int64_t t_ns) noexcept {
  const bool first = !s.seen;
  double u = raw;  // kind angle: the raw value itself
  std::uint32_t rollovers = s.rollovers;
  if (f.kind != ChannelKind::angle) {
    const double m = f.modulus;
    if (first) {
      if (f.kind == ChannelKind::absolute) {
        const double d = raw - f.zero;
        u = f.zero + (d >= 0.5 * m || d < -0.5 * m ? wrap_half(d, m) : d);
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
  // The reference computes direction * 2 pi * (u - zero) / (counts * gear): where its 2 pi (u -
  // zero) overflows (a huge incremental count), so must this (f.overflow_factor: 2 pi; 1 for
  // kind angle, whose reference divides by the gear), or an absurd first reading would be taken.
  const double du = u - f.zero;
  const double wide = du * f.overflow_factor;
  const double angle = du * f.scale;
  double filtered = s.filtered;
  double speed = s.speed;
  const double dt = static_cast<double>(t_ns - s.last_ns) * 1e-9;
  if (first || f.filter == FilterKind::none) {
    filtered = angle;
    speed = 0.0;
  } else if (dt > 0.0) {
    if (f.filter == FilterKind::lowpass) {
      filtered += dt / (dt + f.tau) * (angle - filtered);
    } else {  // One Euro: the speed's low-pass, then the value's at a cutoff rising with it
      speed += dt / (dt + f.tau) * ((angle - filtered) / dt - speed);
      const double k = (f.min_cutoff + f.beta * std::abs(speed)) * dt;  // 2 pi cutoff dt
      // k / (k + 1), and 1 for an infinite k (inf / inf would be NaN; the reference's time
      // constant is then 0 and its coefficient 1).
      const double alpha = k <= std::numeric_limits<double>::max() ? k / (k + 1.0) : 1.0;
      filtered += alpha * (angle - filtered);
    }
  }
  // Not finite (an absurd but finite raw value overflowed): a fault, the state unchanged.
  // x - x is 0 for a finite x and NaN for an infinite or NaN one: one test for the four.
  if (!((wide - wide) + (angle - angle) + (filtered - filtered) + (speed - speed) == 0.0)) {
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
      [&model](std::size_t c, ChannelState& cs, double raw, std::int64_t t) noexcept {
        calibrate_fast(model.fast.channel[c], cs, raw, t);
      },
      [](const SkeletonModel& m, PoseState& s) noexcept { OSTEON_STEP_VARIANT::forward_kinematics(m, s); });
}

}  // namespace osteon::OSTEON_STEP_VARIANT
