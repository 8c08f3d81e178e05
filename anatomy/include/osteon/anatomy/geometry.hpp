#pragma once
// Load-time geometry in double precision: pooled barycentres, least-squares sphere fits
// (geometric, i.e. distances to the sphere, started from an algebraic fit and refined by
// Levenberg-Marquardt) and their robust variants.
#include <osteon/anatomy/error.hpp>
#include <osteon/rt_core/glm_config.hpp>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace osteon {

// Mean of the given points (a pooled barycentre: all vertices of all regions together).
// Accumulated relative to the first point, so large offsets do not cost precision.
[[nodiscard]] glm::dvec3 barycentre(std::span<const glm::dvec3> points,
                                    std::span<const std::uint32_t> indices) noexcept;

struct SphereFit {
  glm::dvec3 centre{0.0};
  double radius = 0.0;
  double rms = 0.0;           // RMS of the geometric residuals |p - c| - r
  double max_residual = 0.0;  // largest |residual|
  double cap_half_angle_deg = 0.0;  // largest angle, seen from the centre, between the mean
                                    // direction of the points and any point (180 for a full sphere)
  std::size_t points = 0;
  std::size_t outliers = 0;   // robust fit only: points given zero weight at the end
  int iterations = 0;
};

enum class SphereFitError { too_few_points, coplanar, did_not_converge };

// Geometric least-squares sphere: minimises sum (|p_i - c| - r)^2. Fails with fewer than 4
// points or (near-)coplanar points (smallest covariance eigenvalue below 1e-12 of the largest).
[[nodiscard]] std::expected<SphereFit, SphereFitError> fit_sphere(
    std::span<const glm::dvec3> points, std::span<const std::uint32_t> indices);

// Robust geometric fit: IRLS with Tukey's biweight on the residuals (scale from the median
// absolute deviation), started from the plain fit. Points with zero final weight are
// reported as outliers; rms/max_residual are over the inliers.
[[nodiscard]] std::expected<SphereFit, SphereFitError> fit_sphere_robust(
    std::span<const glm::dvec3> points, std::span<const std::uint32_t> indices);

// Eigenvalues of a symmetric 3x3 matrix, ascending (Jacobi rotations).
[[nodiscard]] glm::dvec3 symmetric_eigenvalues(const glm::dmat3& m) noexcept;

// Solves the n x n (n <= 4) system A x = b by Gaussian elimination with partial pivoting.
// Returns false if A is singular to working precision.
[[nodiscard]] bool solve_linear(int n, double a[4][4], double b[4], double x[4]) noexcept;

}  // namespace osteon
