#pragma once
// sin and cos together, without a libm call: Cody-Waite reduction to [-pi/4, pi/4] and the
// fdlibm minimax kernels (error below 1 ulp on the kernel interval; below 2e-16 absolute for
// |x| < 1e5, the range of joint angles by far). Outside that range it defers to std::sin/cos.
// noexcept, no allocation, O(1).
#include <cmath>

namespace osteon {

inline void sincos_fast(double x, double& s, double& c) noexcept {
  if (!(std::abs(x) < 1e5)) {
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2Hi = 1.57079632673412561417e+00;  // first 33 bits of pi/2
  constexpr double kPio2Lo = 6.07710050650619224932e-11;  // pi/2 - kPio2Hi
  constexpr double kRound = 0x1.8p52;  // adding and subtracting rounds to the nearest integer
  const double k = (x * kTwoOverPi + kRound) - kRound;
  const double r = (x - k * kPio2Hi) - k * kPio2Lo;
  const double z = r * r;
  // fdlibm __kernel_sin / __kernel_cos coefficients.
  const double sr = r + r * z *
                            (-1.66666666666666324348e-01 +
                             z * (8.33333333332248946124e-03 +
                                  z * (-1.98412698298579493134e-04 +
                                       z * (2.75573137070700676789e-06 +
                                            z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
  const double cr = 1.0 - 0.5 * z +
                    z * z *
                        (4.16666666666666019037e-02 +
                         z * (-1.38888888888741095749e-03 +
                              z * (2.48015872894767294178e-05 +
                                   z * (-2.75573143513906633035e-07 +
                                        z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
  switch (static_cast<long long>(k) & 3) {
    case 0: s = sr; c = cr; break;
    case 1: s = cr; c = -sr; break;
    case 2: s = -sr; c = -cr; break;
    default: s = -cr; c = sr; break;
  }
}

}  // namespace osteon

namespace osteon {

// The fast path's trigonometry, single precision, for |r| <= pi/2 (the half angle of a joint
// rotation after reduction modulo pi: (cos, sin) of r and of r + pi give the same rotation).
// Minimax polynomials (mpmath chebyfit on [0, (pi/2)^2] in r^2, coefficients rounded to float):
// sin degree 9, cos degree 10; approximation error 7e-9 (sin) and 2e-10 (cos); with float
// evaluation the measured error against double std::sin / std::cos over 2^20 points of
// [-pi/2, pi/2] is below 1.2e-7 (tests/rt_core/step_accuracy_test.cpp pins 2.4e-7, i.e. two
// float epsilons). Branch-free and inline, so GCC vectorises the loops that call it.
// V is float, or a SIMD type of floats (std::experimental::simd<float>).
template <class V>
inline void sincos_halfpi(V r, V& s, V& c) noexcept {
  const V z = r * r;
  s = r + r * z * (V(-0.16666658222675323f) + z * (V(0.008333049714565277f) + z * (V(-0.0001980901724891737f) + z * V(2.6051077384181553e-06f))));
  c = V(1.0f) + z * (V(-0.5f) + z * (V(0.04166663438081741f) + z * (V(-0.0013888360699638724f) +
                                                                   z * (V(2.4760109226917848e-05f) + z * V(-2.6050656742881984e-07f)))));
}
inline void sincos_halfpi_f(float r, float& s, float& c) noexcept { sincos_halfpi(r, s, c); }

// The fast path's joint rotation from the reduced half angles h of its three DOF slots and
// their unit axes (an unused slot: angle 0, any axis) is (c0, s0 a0) (c1, s1 a1) (c2, s2 a2),
// with (c, s) = (cos h, sin h): start_halfangle, then mul_halfangle twice. Written once for
// float (step_fast.cpp calls them per bone in a loop GCC vectorises) and for SIMD types of
// floats (the benchmarks compare the two).
// q = q (c, s a): a quaternion times the rotation of one more DOF slot.
template <class V>
inline void mul_halfangle(V& w, V& x, V& y, V& z, V h, V ax, V ay, V az) noexcept {
  V s, c;
  sincos_halfpi(h, s, c);
  const V ux = s * ax, uy = s * ay, uz = s * az;
  const V nw = w * c - x * ux - y * uy - z * uz;
  const V nx = w * ux + x * c + y * uz - z * uy;
  const V ny = w * uy - x * uz + y * c + z * ux;
  const V nz = w * uz + x * uy - y * ux + z * c;
  w = nw;
  x = nx;
  y = ny;
  z = nz;
}
// The first slot: q = (c, s a).
template <class V>
inline void start_halfangle(V& w, V& x, V& y, V& z, V h, V ax, V ay, V az) noexcept {
  V s, c;
  sincos_halfpi(h, s, c);
  w = c;
  x = s * ax;
  y = s * ay;
  z = s * az;
}

// x reduced modulo pi into [-pi/2, pi/2], in double (Cody-Waite with a 33-bit high part of pi:
// exact to below 1e-15 for |x| < 1e6, finite for any finite x; a non-finite x gives -pi/2).
inline double reduce_mod_pi(double x) noexcept {
  constexpr double kInvPi = 0.318309886183790671538;
  constexpr double kPiHi = 3.14159265346825122834;   // 2 * fdlibm pio2_1 (33 bits)
  constexpr double kPiLo = 1.215420101301238449864e-10;  // pi - kPiHi
  constexpr double kRound = 0x1.8p52;
  constexpr double kHalfPi = 1.57079632679489661923;
  const double k = (x * kInvPi + kRound) - kRound;
  double r = (x - k * kPiHi) - k * kPiLo;
  r = r >= -kHalfPi ? r : -kHalfPi;  // also NaN (x not finite, or beyond 2^51)
  r = r <= kHalfPi ? r : kHalfPi;
  return r;
}

}  // namespace osteon
