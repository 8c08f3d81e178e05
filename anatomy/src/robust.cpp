#include <osteon/anatomy/robust.hpp>

#include <algorithm>
#include <bit>
#include <span>
#include <unordered_map>

namespace osteon {
namespace {

struct KeyHash {
  std::size_t operator()(const glm::dvec3& v) const noexcept {
    const auto a = std::bit_cast<std::uint64_t>(v.x + 0.0);
    const auto b = std::bit_cast<std::uint64_t>(v.y + 0.0);
    const auto c = std::bit_cast<std::uint64_t>(v.z + 0.0);
    std::uint64_t h = a * 0x9E3779B97F4A7C15ull;
    h ^= b + 0x7F4A7C159E3779B9ull + (h << 6) + (h >> 2);
    h ^= c + 0x94D049BB133111EBull + (h << 6) + (h >> 2);
    // 32-bit size_t (armhf): fold the high half in, else short mantissas (integers, halves)
    // would all hash to their all-zero low 32 bits.
    if constexpr (sizeof(std::size_t) < sizeof(std::uint64_t)) h ^= h >> 32;
    return static_cast<std::size_t>(h);
  }
};

double median_of(std::vector<double>& v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  double m = *mid;
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), mid));
  return m;
}

}  // namespace

RepairResult repair_misregistered(const Mesh& mesh, const RepairOptions& options) {
  RepairResult out;
  const std::size_t n = mesh.vertices.size();
  out.positions = mesh.vertices;
  out.flagged.assign(n, 0);
  if (mesh.triangles.empty()) return out;
  out.has_connectivity = true;

  // Weld exact duplicates (STL soups, seams) for adjacency only.
  std::vector<std::uint32_t> weld(n);
  std::vector<std::uint32_t> rep;  // welded id -> first original vertex
  {
    std::unordered_map<glm::dvec3, std::uint32_t, KeyHash> ids;
    ids.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      auto [it, inserted] = ids.emplace(mesh.vertices[i], static_cast<std::uint32_t>(rep.size()));
      if (inserted) rep.push_back(static_cast<std::uint32_t>(i));
      weld[i] = it->second;
    }
  }
  const std::size_t m = rep.size();
  std::vector<glm::dvec3> p(m);
  for (std::size_t k = 0; k < m; ++k) p[k] = mesh.vertices[rep[k]];

  // CSR adjacency of welded vertices.
  std::vector<std::uint64_t> edges;
  edges.reserve(mesh.triangles.size() * 6);
  for (const auto& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const std::uint64_t a = weld[t[static_cast<std::size_t>(e)]];
      const std::uint64_t b = weld[t[static_cast<std::size_t>((e + 1) % 3)]];
      if (a == b) continue;
      edges.push_back((a << 32) | b);
      edges.push_back((b << 32) | a);
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  std::vector<std::size_t> start(m + 1, 0);
  for (const auto e : edges) ++start[static_cast<std::size_t>(e >> 32) + 1];  // a 32-bit vertex id
  for (std::size_t k = 0; k < m; ++k) start[k + 1] += start[k];

  auto neighbours = [&](std::size_t v) {
    return std::span<const std::uint64_t>(edges.data() + start[v], start[v + 1] - start[v]);
  };
  auto other = [](std::uint64_t e) { return static_cast<std::uint32_t>(e & 0xFFFFFFFFu); };

  // Detection. A misplaced vertex makes *all* its edges long; a good vertex next to one has
  // only one or two long edges. So compare each vertex's median incident edge length with the
  // median of its neighbours' medians. Repeated on the repaired positions to catch what the
  // first repair uncovered.
  std::vector<std::uint8_t> bad(m, 0);
  std::vector<double> med_edge(m, 0.0);
  std::vector<double> tmp;
  std::vector<std::uint8_t> good(m, 1);
  auto repair = [&]() {
    // Each flagged vertex takes the mean of its good (or already repaired) neighbours; rounds
    // let repairs propagate into clusters of misplaced vertices. (Adding back the neighbours'
    // mean umbrella vector, a bi-Laplacian fill, was tried: better on scattered outliers,
    // unstable on biased ones, so it is not used.)
    for (std::size_t v = 0; v < m; ++v) good[v] = bad[v] ? 0 : 1;
    std::vector<std::pair<std::uint32_t, glm::dvec3>> updates;
    for (int round = 0; round < 32; ++round) {
      updates.clear();
      for (std::size_t v = 0; v < m; ++v) {
        if (good[v]) continue;
        glm::dvec3 sum(0.0);
        int cnt = 0;
        for (auto e : neighbours(v))
          if (good[other(e)]) {
            sum += p[other(e)];
            ++cnt;
          }
        if (cnt > 0) updates.emplace_back(static_cast<std::uint32_t>(v), sum / static_cast<double>(cnt));
      }
      if (updates.empty()) break;
      for (const auto& [v, pos] : updates) {
        p[v] = pos;
        good[v] = 1;
      }
    }
  };
  for (int pass = 0; pass < options.passes; ++pass) {
    for (std::size_t v = 0; v < m; ++v) {
      tmp.clear();
      for (auto e : neighbours(v)) tmp.push_back(glm::length(p[other(e)] - p[v]));
      med_edge[v] = tmp.empty() ? 0.0 : median_of(tmp);
    }
    bool changed = false;
    for (std::size_t v = 0; v < m; ++v) {
      if (bad[v] || neighbours(v).size() < 3) continue;
      tmp.clear();
      for (auto e : neighbours(v)) tmp.push_back(med_edge[other(e)]);
      const double typical = median_of(tmp);
      if (typical > 0.0 && med_edge[v] > options.threshold * typical) {
        bad[v] = 1;
        changed = true;
      }
    }
    if (!changed) break;
    repair();
  }
  for (std::size_t i = 0; i < n; ++i) {
    const auto w = weld[i];
    if (bad[w]) {
      out.flagged[i] = 1;
      ++out.flagged_count;
      if (!good[w]) ++out.unrepaired_count;
      out.positions[i] = p[w];
    }
  }
  return out;
}

}  // namespace osteon
