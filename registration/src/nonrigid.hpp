#pragma once
// The non-rigid stage: optimal-step non-rigid ICP (Amberg, Romdhani and Vetter, CVPR 2007).
// Every template vertex carries an affine transform X_i (4x3); the cost is
//   alpha^2 * sum over template edges (i,j) of |G (X_i - X_j)|^2  +  sum_i w_i |X_i^T v_i - u_i|^2
//   + (n/m) sum over m patient points p of |sum_k b_k X_k^T v_k - p|^2
// with u_i the patient point nearest to the deformed vertex, w_i zero where that point is on an
// open edge of the scan (a hole or a cut), too far, or faces the other way; and b_k the
// barycentric weights of the closest point of the deformed surface to p (the symmetric term,
// Amberg's cost has the first two only: with it, vertices cannot slide along the surface, which
// is what places the labels). For each stiffness
// alpha, from stiff to supple, correspondences and solve alternate until the transforms settle;
// each solve is one sparse Cholesky factorisation of the 4n x 4n normal equations (Eigen's
// SimplicialLDLT). Coordinates are centred and scaled to unit RMS radius first, so the schedule
// does not depend on units or size.
#include "surface.hpp"

#include <vector>

namespace osteon::registration::detail {

struct NonrigidTarget {
  const Points* points = nullptr;                  // the patient, template units, scan frame
  // Patient points that also pull the template (patient -> closest point of the deformed
  // template surface, a row over the triangle's three corners): the symmetric term that keeps
  // template vertices from sliding along the surface. Empty: template -> patient only.
  std::vector<std::uint32_t> pulling;
  const Points* normals = nullptr;
  const std::vector<std::uint8_t>* boundary = nullptr;
  const PointIndex* index = nullptr;               // over *points
  bool flip_normals = false;                       // the scan's triangles wind the other way
};

struct NonrigidOptions {
  std::vector<double> stiffness{50.0, 20.0, 10.0, 5.0, 2.0, 1.0, 0.5, 0.2, 0.1};
  int max_iterations_per_step = 4;
  double max_distance = 0.1;         // correspondences farther than this (unit RMS radius) are dropped
  double min_normal_cos = 0.5;       // and those whose normals are more than 60 degrees apart
};

struct NonrigidResult {
  Points deformed;                    // template vertices after the stage, the patient's frame
  std::vector<std::uint8_t> matched;  // 1: the vertex found patient surface in the last iteration
  int iterations = 0;
};

// `vertices`: the template's vertices already placed by the similarity (template units, scan frame).
[[nodiscard]] NonrigidResult nonrigid_icp(const Points& vertices, const Triangles& triangles,
                                          const NonrigidTarget& target, const NonrigidOptions& options = {});

// Whether the scan's normals point against the template's (placed) normals for most pairs.
[[nodiscard]] bool normals_opposed(const Points& vertices, const Triangles& triangles, const NonrigidTarget& target);

}  // namespace osteon::registration::detail
