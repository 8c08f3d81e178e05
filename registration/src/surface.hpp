#pragma once
// A surface as registration sees it: unique positions (welded), per-vertex normals, open-edge
// (boundary) flags, and a nearest-neighbour index over points (nanoflann's k-d tree).
#include <osteon/anatomy/mesh.hpp>

#include <Eigen/Core>
#include <nanoflann.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace osteon::registration::detail {

using Points = std::vector<Eigen::Vector3d>;
using Triangles = std::vector<std::array<std::uint32_t, 3>>;

struct Surface {
  Points points;                          // unique positions
  Triangles triangles;                    // over the unique positions, degenerate ones dropped
  Points normals;                         // area-weighted, unit (zero where no triangle)
  std::vector<std::uint8_t> boundary;     // 1: on an edge used by one triangle only
  std::vector<std::uint32_t> unique_of;   // stored vertex -> unique index (identity when none repeat)
};

// Unique positions by exact value (an STL's shared corners are bit-identical copies).
[[nodiscard]] Surface weld(const Mesh& mesh);

// Normals and boundary flags of `points` + `triangles` (recomputed after a deformation).
void compute_normals(const Points& points, const Triangles& triangles, Points& normals);
[[nodiscard]] std::vector<std::uint8_t> open_edge_vertices(std::size_t vertex_count, const Triangles& triangles);

// One level of midpoint subdivision (every triangle into 4; old vertices keep their indices).
// A midpoint is in a region iff both ends of its edge are; a triangle's four children keep its
// part. (Registration deforms the template subdivided once: finer than the coarse template,
// so its flat facets follow a smooth scan, with the same regions.)
void subdivide(Points& points, Triangles& triangles, std::vector<std::vector<std::uint16_t>>& vertex_regions,
               std::vector<std::uint32_t>& triangle_part);

// The connected component of every vertex (0, 1, ...; by shared triangle corners).
[[nodiscard]] std::vector<std::uint32_t> components(std::size_t vertex_count, const Triangles& triangles);

// Points uniformly by area on the triangles (deterministic for a seed); each carries its
// triangle (for labels and parts).
struct Samples {
  Points points;
  std::vector<std::uint32_t> triangle;
};
[[nodiscard]] Samples sample_surface(const Points& points, const Triangles& triangles, std::size_t count,
                                     std::uint32_t seed);

// `count` indices of [0, n) spread evenly (every n/count-th after a seeded shuffle of strides).
[[nodiscard]] std::vector<std::uint32_t> subsample(std::size_t n, std::size_t count, std::uint32_t seed);

// A k-d tree over a point set that outlives it.
class PointIndex {
 public:
  explicit PointIndex(const Points& points);
  ~PointIndex();
  PointIndex(const PointIndex&) = delete;
  PointIndex& operator=(const PointIndex&) = delete;
  struct Hit {
    std::uint32_t index;
    double squared_distance;
  };
  [[nodiscard]] Hit nearest(const Eigen::Vector3d& q) const;
  // Up to k nearest, closest first, into `out` (resized).
  void nearest(const Eigen::Vector3d& q, std::size_t k, std::vector<Hit>& out) const;
  // Every point within `radius` (indices, any order).
  void within(const Eigen::Vector3d& q, double radius, std::vector<std::uint32_t>& out) const;
  [[nodiscard]] std::size_t size() const noexcept { return points_->size(); }

 private:
  struct Adaptor {
    const Points* pts;
    [[nodiscard]] std::size_t kdtree_get_point_count() const { return pts->size(); }
    [[nodiscard]] double kdtree_get_pt(std::size_t i, std::size_t d) const {
      return (*pts)[i][static_cast<Eigen::Index>(d)];
    }
    template <class Box>
    bool kdtree_get_bbox(Box& /*unused*/) const {
      return false;
    }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, 3,
                                                   std::uint32_t>;
  const Points* points_;
  Adaptor adaptor_;
  std::unique_ptr<Tree> tree_;
};

[[nodiscard]] inline Eigen::Vector3d to_eigen(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

}  // namespace osteon::registration::detail
