#include "surface.hpp"

#include <algorithm>
#include <bit>
#include <iterator>
#include <cmath>
#include <random>
#include <unordered_map>

namespace osteon::registration::detail {

namespace {
struct KeyHash {
  std::size_t operator()(const std::array<std::uint64_t, 3>& k) const noexcept {
    std::uint64_t h = k[0] * 0x9E3779B97F4A7C15ull;
    h ^= k[1] + 0x632BE59BD9B4E019ull + (h << 6) + (h >> 2);
    h ^= k[2] + 0x85EBCA77C2B2AE63ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};
std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v == 0.0 ? 0.0 : v); }  // -0 == +0
}  // namespace

Surface weld(const Mesh& mesh) {
  Surface s;
  const std::size_t n = mesh.vertices.size();
  s.unique_of.resize(n);
  std::unordered_map<std::array<std::uint64_t, 3>, std::uint32_t, KeyHash> seen;
  seen.reserve(n);
  s.points.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& v = mesh.vertices[i];
    const std::array<std::uint64_t, 3> key{bits(v.x), bits(v.y), bits(v.z)};
    auto [it, inserted] = seen.try_emplace(key, static_cast<std::uint32_t>(s.points.size()));
    if (inserted) s.points.push_back(to_eigen(v));
    s.unique_of[i] = it->second;
  }
  s.triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    const std::array<std::uint32_t, 3> u{s.unique_of[t[0]], s.unique_of[t[1]], s.unique_of[t[2]]};
    if (u[0] == u[1] || u[1] == u[2] || u[0] == u[2]) continue;
    s.triangles.push_back(u);
  }
  compute_normals(s.points, s.triangles, s.normals);
  s.boundary = open_edge_vertices(s.points.size(), s.triangles);
  return s;
}

void compute_normals(const Points& points, const Triangles& triangles, Points& normals) {
  normals.assign(points.size(), Eigen::Vector3d::Zero());
  for (const auto& t : triangles) {
    const Eigen::Vector3d n = (points[t[1]] - points[t[0]]).cross(points[t[2]] - points[t[0]]);
    for (auto v : t) normals[v] += n;  // area-weighted (|n| = twice the area)
  }
  for (auto& n : normals) {
    const double len = n.norm();
    if (len > 0.0) n /= len;
  }
}

std::vector<std::uint8_t> open_edge_vertices(std::size_t vertex_count, const Triangles& triangles) {
  std::vector<std::uint64_t> edges;
  edges.reserve(triangles.size() * 3);
  for (const auto& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
      if (a > b) std::swap(a, b);
      edges.push_back((std::uint64_t{a} << 32) | b);
    }
  }
  std::sort(edges.begin(), edges.end());
  std::vector<std::uint8_t> open(vertex_count, 0);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if (j - i == 1) {
      open[static_cast<std::uint32_t>(edges[i] >> 32)] = 1;
      open[static_cast<std::uint32_t>(edges[i] & 0xFFFFFFFFu)] = 1;
    }
    i = j;
  }
  return open;
}

void subdivide(Points& points, Triangles& triangles, std::vector<std::vector<std::uint16_t>>& vertex_regions,
               std::vector<std::uint32_t>& triangle_part) {
  std::unordered_map<std::uint64_t, std::uint32_t> mid;
  mid.reserve(triangles.size() * 2);
  auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
    const std::uint64_t key = a < b ? (std::uint64_t{a} << 32) | b : (std::uint64_t{b} << 32) | a;
    auto [it, inserted] = mid.try_emplace(key, static_cast<std::uint32_t>(points.size()));
    if (inserted) {
      points.push_back(0.5 * (points[a] + points[b]));
      std::vector<std::uint16_t> both;
      std::set_intersection(vertex_regions[a].begin(), vertex_regions[a].end(), vertex_regions[b].begin(),
                            vertex_regions[b].end(), std::back_inserter(both));
      vertex_regions.push_back(std::move(both));
    }
    return it->second;
  };
  Triangles out;
  std::vector<std::uint32_t> parts;
  out.reserve(triangles.size() * 4);
  parts.reserve(triangles.size() * 4);
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    const auto [a, b, c] = triangles[i];
    const auto ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    out.push_back({a, ab, ca});
    out.push_back({ab, b, bc});
    out.push_back({ca, bc, c});
    out.push_back({ab, bc, ca});
    for (int k = 0; k < 4; ++k) parts.push_back(triangle_part[i]);
  }
  triangles = std::move(out);
  triangle_part = std::move(parts);
}

std::vector<std::uint32_t> components(std::size_t vertex_count, const Triangles& triangles) {
  std::vector<std::uint32_t> parent(vertex_count);
  for (std::size_t i = 0; i < vertex_count; ++i) parent[i] = static_cast<std::uint32_t>(i);
  auto find = [&](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const auto& t : triangles) {
    const auto a = find(t[0]);
    for (std::size_t k = 1; k < 3; ++k) {
      const auto b = find(t[k]);
      if (a != b) parent[b] = a;
    }
  }
  std::vector<std::uint32_t> label(vertex_count), id(vertex_count, 0xFFFFFFFFu);
  std::uint32_t next = 0;
  for (std::size_t i = 0; i < vertex_count; ++i) {
    const auto r = find(static_cast<std::uint32_t>(i));
    if (id[r] == 0xFFFFFFFFu) id[r] = next++;
    label[i] = id[r];
  }
  return label;
}

Samples sample_surface(const Points& points, const Triangles& triangles, std::size_t count, std::uint32_t seed) {
  Samples out;
  if (triangles.empty()) {  // a point set: its own points, evenly picked
    for (auto i : subsample(points.size(), count, seed)) {
      out.points.push_back(points[i]);
      out.triangle.push_back(0);
    }
    return out;
  }
  std::vector<double> cum(triangles.size());
  double total = 0.0;
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    const auto& t = triangles[i];
    total += 0.5 * (points[t[1]] - points[t[0]]).cross(points[t[2]] - points[t[0]]).norm();
    cum[i] = total;
  }
  std::mt19937 rng(seed);
  auto uniform = [&rng] { return static_cast<double>(rng() >> 5) * (1.0 / 134217728.0); };  // [0,1), 27 bits
  out.points.reserve(count + triangles.size());
  // Every triangle's centroid (so no small triangle is missed), then area-uniform points.
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    const auto& t = triangles[i];
    out.points.push_back((points[t[0]] + points[t[1]] + points[t[2]]) / 3.0);
    out.triangle.push_back(static_cast<std::uint32_t>(i));
  }
  for (std::size_t k = 0; k < count; ++k) {
    const double r = uniform() * total;
    const auto it = std::upper_bound(cum.begin(), cum.end(), r);
    const auto ti = static_cast<std::size_t>(std::min<std::ptrdiff_t>(it - cum.begin(), static_cast<std::ptrdiff_t>(cum.size()) - 1));
    double a = uniform(), b = uniform();
    if (a + b > 1.0) {
      a = 1.0 - a;
      b = 1.0 - b;
    }
    const auto& t = triangles[ti];
    out.points.push_back(points[t[0]] + a * (points[t[1]] - points[t[0]]) + b * (points[t[2]] - points[t[0]]));
    out.triangle.push_back(static_cast<std::uint32_t>(ti));
  }
  return out;
}

std::vector<std::uint32_t> subsample(std::size_t n, std::size_t count, std::uint32_t seed) {
  std::vector<std::uint32_t> idx;
  if (n == 0) return idx;
  if (count >= n) {
    idx.resize(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = static_cast<std::uint32_t>(i);
    return idx;
  }
  std::mt19937 rng(seed);
  idx.reserve(count);
  const double stride = static_cast<double>(n) / static_cast<double>(count);
  for (std::size_t k = 0; k < count; ++k) {
    const double jitter = static_cast<double>(rng() >> 5) * (1.0 / 134217728.0);
    const auto i = static_cast<std::size_t>((static_cast<double>(k) + jitter) * stride);
    idx.push_back(static_cast<std::uint32_t>(std::min(i, n - 1)));
  }
  return idx;
}

PointIndex::PointIndex(const Points& points) : points_(&points), adaptor_{&points} {
  tree_ = std::make_unique<Tree>(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(12));  // builds it
}

PointIndex::~PointIndex() = default;

PointIndex::Hit PointIndex::nearest(const Eigen::Vector3d& q) const {
  std::uint32_t i = 0;
  double d2 = 0.0;
  tree_->knnSearch(q.data(), 1, &i, &d2);
  return {i, d2};
}

void PointIndex::nearest(const Eigen::Vector3d& q, std::size_t k, std::vector<Hit>& out) const {
  std::array<std::uint32_t, 16> idx{};
  std::array<double, 16> d2{};
  k = std::min<std::size_t>(k, idx.size());
  const std::size_t got = tree_->knnSearch(q.data(), k, idx.data(), d2.data());
  out.resize(got);
  for (std::size_t i = 0; i < got; ++i) out[i] = {idx[i], d2[i]};
}

void PointIndex::within(const Eigen::Vector3d& q, double radius, std::vector<std::uint32_t>& out) const {
  std::vector<std::pair<std::uint32_t, double>> found;
  nanoflann::SearchParams params;
  params.sorted = false;
  tree_->radiusSearch(q.data(), radius * radius, found, params);  // nanoflann 1.4: a squared radius
  out.clear();
  out.reserve(found.size());
  for (const auto& f : found) out.push_back(f.first);
}

}  // namespace osteon::registration::detail
