#pragma once
// Label transfer: each patient point takes the regions of the closest point of the deformed
// template's surface.
// It also takes the part of that triangle (for the skin) and its distance (the residual).
#include "surface.hpp"

#include <cstdint>
#include <vector>

namespace osteon::registration::detail {

struct TransferSource {
  const Points* vertices = nullptr;                                // the deformed template
  const Triangles* triangles = nullptr;
  const std::vector<std::uint32_t>* triangle_part = nullptr;       // part of each triangle
  const std::vector<std::vector<std::uint16_t>>* vertex_regions = nullptr;  // region ids of each vertex
  std::size_t region_count = 0;
};

struct TransferResult {
  std::vector<std::vector<std::uint32_t>> region_points;  // per region id: patient point indices, ascending
  std::vector<std::uint32_t> point_part;                  // per patient point
  std::vector<double> distance;                           // per patient point, to the deformed surface
};

// Points farther than `max_distance` from the surface take no region (they keep their part).
[[nodiscard]] TransferResult transfer_labels(const TransferSource& source, const Points& patient, double max_distance);

// The closest point of triangle (a, b, c) to p, as barycentric weights (Ericson, Real-Time
// Collision Detection, 5.1.5).
[[nodiscard]] Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace osteon::registration::detail
