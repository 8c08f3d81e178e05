#include "nonrigid.hpp"

#include "transfer.hpp"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstdlib>

namespace osteon::registration::detail {

namespace {
std::vector<std::array<std::uint32_t, 2>> edges_of(const Triangles& triangles) {
  std::vector<std::uint64_t> e;
  e.reserve(triangles.size() * 3);
  for (const auto& t : triangles)
    for (std::size_t k = 0; k < 3; ++k) {
      std::uint32_t a = t[k], b = t[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      e.push_back((std::uint64_t{a} << 32) | b);
    }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  std::vector<std::array<std::uint32_t, 2>> out;
  out.reserve(e.size());
  for (auto v : e) out.push_back({static_cast<std::uint32_t>(v >> 32), static_cast<std::uint32_t>(v & 0xFFFFFFFFu)});
  return out;
}
}  // namespace

bool normals_opposed(const Points& vertices, const Triangles& triangles, const NonrigidTarget& target) {
  Points tn;
  compute_normals(vertices, triangles, tn);
  long votes = 0;
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    if (tn[i].squaredNorm() == 0.0) continue;
    const auto hit = target.index->nearest(vertices[i]);
    const double d = tn[i].dot((*target.normals)[hit.index]);
    votes += d > 0.0 ? 1 : (d < 0.0 ? -1 : 0);
  }
  return votes < 0;
}

NonrigidResult nonrigid_icp(const Points& vertices, const Triangles& triangles, const NonrigidTarget& target,
                            const NonrigidOptions& options) {
  const std::size_t n = vertices.size();
  NonrigidResult out;
  out.matched.assign(n, 0);
  if (n == 0) return out;
  // Centred, unit RMS radius.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : vertices) c += v;
  c /= static_cast<double>(n);
  double rr = 0.0;
  for (const auto& v : vertices) rr += (v - c).squaredNorm();
  const double L = std::max(std::sqrt(rr / static_cast<double>(n)), 1e-300);
  std::vector<Eigen::Vector4d> vbar(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x = (vertices[i] - c) / L;
    vbar[i] = Eigen::Vector4d(x.x(), x.y(), x.z(), 1.0);
  }
  const auto edges = edges_of(triangles);
  const auto N = static_cast<Eigen::Index>(4 * n);
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(N, 3);
  for (std::size_t i = 0; i < n; ++i) X.block<3, 3>(static_cast<Eigen::Index>(4 * i), 0).setIdentity();

  Points current(n), current_normals;
  std::vector<Eigen::Vector3d> target_pt(n);
  std::vector<double> w(n, 0.0);
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(16 * n + 40 * edges.size() + 144 * target.pulling.size());
  const ClosestPoint closest(n, triangles);  // for the symmetric term
  const double pull_weight =
      target.pulling.empty() ? 0.0 : static_cast<double>(n) / static_cast<double>(target.pulling.size());
  std::vector<PointIndex::Hit> hits;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  bool analysed = false;
  const double gamma2 = 1.0;  // G = diag(1, 1, 1, gamma): translation weighed like the linear part

  auto deformed = [&](std::size_t i) -> Eigen::Vector3d {
    return X.block<4, 3>(static_cast<Eigen::Index>(4 * i), 0).transpose() * vbar[i];
  };
  for (double alpha : options.stiffness) {
    for (int it = 0; it < options.max_iterations_per_step; ++it) {
      ++out.iterations;
      for (std::size_t i = 0; i < n; ++i) current[i] = c + L * deformed(i);
      compute_normals(current, triangles, current_normals);
      for (std::size_t i = 0; i < n; ++i) {
        const auto hit = target.index->nearest(current[i]);
        const Eigen::Vector3d& u = (*target.points)[hit.index];
        const double dist = std::sqrt(hit.squared_distance) / L;
        bool ok = dist <= options.max_distance && (*target.boundary)[hit.index] == 0;
        if (ok && current_normals[i].squaredNorm() > 0.0 && (*target.normals)[hit.index].squaredNorm() > 0.0) {
          double cs = current_normals[i].dot((*target.normals)[hit.index]);
          if (target.flip_normals) cs = -cs;
          ok = cs >= options.min_normal_cos;
        }
        w[i] = ok ? 1.0 : 0.0;
        out.matched[i] = ok ? 1 : 0;
        target_pt[i] = (u - c) / L;
      }
      trip.clear();
      Eigen::MatrixXd B = Eigen::MatrixXd::Zero(N, 3);
      const double a2 = alpha * alpha;
      // The symmetric term: rows over the corners of the closest triangle.
      if (pull_weight > 0.0) {
        const PointIndex vindex(current);
        for (auto pi : target.pulling) {
          const Eigen::Vector3d& p = (*target.points)[pi];
          const auto hit = closest(p, current, vindex, 3, hits);
          const double best = hit.found ? hit.squared_distance : std::numeric_limits<double>::infinity();
          const std::uint32_t bt = hit.triangle;
          const Eigen::Vector3d& bw = hit.weights;
          if (!(best <= options.max_distance * options.max_distance * L * L)) continue;
          const auto& t = triangles[bt];
          const Eigen::Vector3d pn = (p - c) / L;
          for (std::size_t a = 0; a < 3; ++a) {
            const auto ba = static_cast<Eigen::Index>(4 * t[a]);
            const double wa = bw(static_cast<Eigen::Index>(a));
            if (wa == 0.0) continue;
            for (std::size_t b = 0; b < 3; ++b) {
              const double wb = bw(static_cast<Eigen::Index>(b));
              if (wb == 0.0) continue;
              const auto bb = static_cast<Eigen::Index>(4 * t[b]);
              const double f = pull_weight * wa * wb;
              for (int r = 0; r < 4; ++r)
                for (int q = 0; q < 4; ++q) trip.emplace_back(ba + r, bb + q, f * vbar[t[a]](r) * vbar[t[b]](q));
            }
            for (int r = 0; r < 4; ++r) B.row(ba + r) += pull_weight * wa * vbar[t[a]](r) * pn.transpose();
          }
        }
      }
      for (const auto& e : edges) {
        // Full 4x4 blocks between neighbours (zeros where nothing lands), so that the pattern,
        // and with it the symbolic factorisation, is the same every iteration.
        for (int r = 0; r < 4; ++r)
          for (int q = 0; q < 4; ++q) {
            const auto ii = static_cast<Eigen::Index>(4 * e[0]) + r, jj = static_cast<Eigen::Index>(4 * e[1]) + q;
            trip.emplace_back(ii, jj, 0.0);
            trip.emplace_back(jj, ii, 0.0);
          }
        for (int k = 0; k < 4; ++k) {
          const double g = (k == 3 ? gamma2 : 1.0) * a2;
          const auto ii = static_cast<Eigen::Index>(4 * e[0]) + k, jj = static_cast<Eigen::Index>(4 * e[1]) + k;
          trip.emplace_back(ii, ii, g);
          trip.emplace_back(jj, jj, g);
          trip.emplace_back(ii, jj, -g);
          trip.emplace_back(jj, ii, -g);
        }
      }
      for (std::size_t i = 0; i < n; ++i) {
        const auto base = static_cast<Eigen::Index>(4 * i);
        const double wi = w[i];
        // A tiny data weight on unmatched vertices keeps the system positive definite on parts
        // of the template with no correspondence at all.
        const double ww = wi > 0.0 ? wi : 1e-8;
        const Eigen::Vector3d u = wi > 0.0 ? target_pt[i] : Eigen::Vector3d(deformed(i));
        for (int r = 0; r < 4; ++r) {
          for (int q = 0; q < 4; ++q) trip.emplace_back(base + r, base + q, ww * vbar[i](r) * vbar[i](q));
          B.row(base + r) += ww * vbar[i](r) * u.transpose();
        }
      }
      Eigen::SparseMatrix<double> A(N, N);
      A.setFromTriplets(trip.begin(), trip.end());
      if (!analysed) {
        solver.analyzePattern(A);
        analysed = true;
      }
      solver.factorize(A);
      if (solver.info() != Eigen::Success) break;
      Eigen::MatrixXd Xn = solver.solve(B);
      if (solver.info() != Eigen::Success || !Xn.allFinite()) break;
      const double change = (Xn - X).norm() / std::sqrt(static_cast<double>(n));
      X = std::move(Xn);
      if (change < 1e-4) break;
    }
  }
  out.deformed.resize(n);
  for (std::size_t i = 0; i < n; ++i) out.deformed[i] = c + L * deformed(i);
  return out;
}

}  // namespace osteon::registration::detail
