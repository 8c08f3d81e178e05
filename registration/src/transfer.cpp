#include "transfer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace osteon::registration::detail {

Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {1.0, 0.0, 0.0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {0.0, 1.0, 0.0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    return {1.0 - v, v, 0.0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {0.0, 0.0, 1.0};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    return {1.0 - w, 0.0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0.0, 1.0 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0.0)) return {1.0, 0.0, 0.0};  // a degenerate triangle: its first corner
  const double v = vb / denom, w = vc / denom;
  return {1.0 - v - w, v, w};
}

namespace {
// A point is in a region when every corner its closest point leans on is: the region's surface
// is the template triangles whose corners are all labelled (and the labelled edges and
// vertices), as subdividing a labelled mesh carries it (a midpoint is in iff both ends are).
constexpr double kInside = 1.0 - 1e-6;
}  // namespace

ClosestPoint::ClosestPoint(std::size_t vertex_count, const Triangles& triangles)
    : triangles_(&triangles), start_(vertex_count + 1, 0) {
  for (const auto& t : triangles)
    for (auto v : t) ++start_[v + 1];
  for (std::size_t i = 0; i < vertex_count; ++i) start_[i + 1] += start_[i];
  tri_of_.resize(start_.back());
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t ti = 0; ti < triangles.size(); ++ti)
    for (auto v : triangles[ti]) tri_of_[fill[v]++] = static_cast<std::uint32_t>(ti);
}

ClosestPoint::Hit ClosestPoint::operator()(const Eigen::Vector3d& p, const Points& V, const PointIndex& index,
                                           std::size_t k, std::vector<PointIndex::Hit>& scratch) const {
  Hit best;
  best.squared_distance = std::numeric_limits<double>::infinity();
  index.nearest(p, k, scratch);
  for (const auto& h : scratch) {
    for (auto j = start_[h.index]; j < start_[h.index + 1]; ++j) {
      const auto ti = tri_of_[j];
      const auto& t = (*triangles_)[ti];
      const Eigen::Vector3d w = closest_on_triangle(p, V[t[0]], V[t[1]], V[t[2]]);
      const double d2 = (w(0) * V[t[0]] + w(1) * V[t[1]] + w(2) * V[t[2]] - p).squaredNorm();
      if (d2 < best.squared_distance) {
        best = {true, ti, w, d2};
      }
    }
  }
  return best;
}

TransferResult transfer_labels(const TransferSource& src, const Points& patient, double max_distance) {
  const Points& V = *src.vertices;
  const Triangles& T = *src.triangles;
  TransferResult out;
  out.region_points.resize(src.region_count);
  out.point_part.assign(patient.size(), 0);
  out.distance.assign(patient.size(), std::numeric_limits<double>::infinity());
  if (V.empty() || T.empty()) return out;
  const ClosestPoint closest(V.size(), T);
  const PointIndex index(V);
  std::vector<PointIndex::Hit> hits;
  std::vector<std::uint16_t> cand;
  for (std::size_t pi = 0; pi < patient.size(); ++pi) {
    const Eigen::Vector3d& p = patient[pi];
    const auto hit = closest(p, V, index, 4, hits);
    const double best = hit.found ? hit.squared_distance : std::numeric_limits<double>::infinity();
    const std::uint32_t best_t = hit.triangle;
    const Eigen::Vector3d& best_w = hit.weights;
    if (!std::isfinite(best)) continue;  // an isolated template vertex (no triangle): no label
    out.distance[pi] = std::sqrt(best);
    out.point_part[pi] = (*src.triangle_part)[best_t];
    if (out.distance[pi] > max_distance) continue;
    const auto& t = T[best_t];
    cand.clear();
    for (auto v : t) cand.insert(cand.end(), (*src.vertex_regions)[v].begin(), (*src.vertex_regions)[v].end());
    std::sort(cand.begin(), cand.end());
    cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
    for (auto r : cand) {
      double ind = 0.0;
      for (std::size_t k = 0; k < 3; ++k) {
        const auto& regs = (*src.vertex_regions)[t[k]];
        if (std::binary_search(regs.begin(), regs.end(), r)) ind += best_w(static_cast<Eigen::Index>(k));
      }
      if (ind > kInside) out.region_points[r].push_back(static_cast<std::uint32_t>(pi));
    }
  }
  return out;
}

}  // namespace osteon::registration::detail
