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

// The closest point of a triangle mesh's surface to a query: the triangles around the k nearest
// vertices are searched (vertex -> incident triangles built once; the vertices may move between
// queries, as the non-rigid stage's do: pass the index over their current positions).
class ClosestPoint {
 public:
  ClosestPoint(std::size_t vertex_count, const Triangles& triangles);
  struct Hit {
    bool found = false;            // false: the nearest vertices have no triangle
    std::uint32_t triangle = 0;
    Eigen::Vector3d weights{1.0, 0.0, 0.0};  // barycentric, over the triangle's corners
    double squared_distance = 0.0;
  };
  [[nodiscard]] Hit operator()(const Eigen::Vector3d& p, const Points& vertices, const PointIndex& index,
                               std::size_t k, std::vector<PointIndex::Hit>& scratch) const;

 private:
  const Triangles* triangles_;
  std::vector<std::uint32_t> start_, tri_of_;  // CSR: vertex -> incident triangles
};

// Points farther than `max_distance` from the surface take no region (they keep their part).
[[nodiscard]] TransferResult transfer_labels(const TransferSource& source, const Points& patient, double max_distance);

// The closest point of triangle (a, b, c) to p, as barycentric weights (Ericson, Real-Time
// Collision Detection, 5.1.5).
[[nodiscard]] Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace osteon::registration::detail
