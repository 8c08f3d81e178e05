#include "similarity.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace osteon::registration::detail {

namespace {
double nth_squared(std::vector<double> d2, double keep) {  // the keep-quantile of the squared distances
  if (d2.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(std::clamp(keep, 0.0, 1.0) * static_cast<double>(d2.size() - 1));
  std::nth_element(d2.begin(), d2.begin() + static_cast<std::ptrdiff_t>(k), d2.end());
  return d2[k];
}
}  // namespace

IcpResult icp_similarity(const IcpTarget& target, const Points& patient, const Similarity& start, int max_iterations) {
  IcpResult r;
  r.T = start;
  const std::size_t n = patient.size();
  std::vector<std::uint32_t> match(n);
  std::vector<double> d2(n);
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  double prev = std::numeric_limits<double>::infinity();
  for (int it = 0; it < max_iterations; ++it) {
    for (std::size_t i = 0; i < n; ++i) {
      const auto hit = target.index->nearest(r.T.inverse(patient[i]));
      match[i] = hit.index;
      d2[i] = hit.squared_distance * r.T.s * r.T.s;
    }
    const double cut = nth_squared(d2, target.keep);
    Eigen::Index m = 0;
    double sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (d2[i] > cut) continue;
      src.col(m) = (*target.samples)[match[i]];
      dst.col(m) = patient[i];
      sum += d2[i];
      ++m;
    }
    r.rms = m > 0 ? std::sqrt(sum / static_cast<double>(m)) : 0.0;
    r.iterations = it + 1;
    if (m < 4) break;
    const Eigen::Matrix4d A = Eigen::umeyama(src.leftCols(m), dst.leftCols(m), true);
    Similarity next;
    next.s = A.block<3, 1>(0, 0).norm();
    next.R = A.block<3, 3>(0, 0) / next.s;
    next.t = A.block<3, 1>(0, 3);
    if (next.s < target.min_scale || next.s > target.max_scale) {  // keep the rotation, clamp the scale
      next.s = std::clamp(next.s, target.min_scale, target.max_scale);
      const Eigen::Vector3d ms = src.leftCols(m).rowwise().mean(), md = dst.leftCols(m).rowwise().mean();
      next.t = md - next.s * (next.R * ms);
    }
    r.T = next;
    if (std::abs(prev - r.rms) <= 1e-7 * std::max(r.rms, 1e-300) && it > 2) break;
    prev = r.rms;
  }
  // The residual of the final transform.
  if (n > 0) {
    for (std::size_t i = 0; i < n; ++i) d2[i] = target.index->nearest(r.T.inverse(patient[i])).squared_distance * r.T.s * r.T.s;
    const double cut = nth_squared(d2, target.keep);
    double sum = 0.0;
    std::size_t m = 0;
    for (double v : d2)
      if (v <= cut) {
        sum += v;
        ++m;
      }
    r.rms = m > 0 ? std::sqrt(sum / static_cast<double>(m)) : 0.0;
  }
  return r;
}

Principal principal_axes(const Points& points) {
  Principal p;
  p.centroid.setZero();
  for (const auto& v : points) p.centroid += v;
  p.centroid /= static_cast<double>(std::max<std::size_t>(points.size(), 1));
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& v : points) {
    const Eigen::Vector3d d = v - p.centroid;
    C += d * d.transpose();
  }
  C /= static_cast<double>(std::max<std::size_t>(points.size(), 1));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);  // ascending
  p.axes.col(0) = es.eigenvectors().col(2);
  p.axes.col(1) = es.eigenvectors().col(1);
  p.axes.col(2) = p.axes.col(0).cross(p.axes.col(1));
  p.variances = Eigen::Vector3d(es.eigenvalues()(2), es.eigenvalues()(1), es.eigenvalues()(0));
  return p;
}

std::vector<Similarity> starts(const Principal& tmpl, const Principal& patient, double scale, bool extended) {
  // The 24 proper signed permutations.
  std::vector<Eigen::Matrix3d> cube;
  const std::array<std::array<int, 3>, 6> perms{{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (const auto& p : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r) C(r, p[static_cast<std::size_t>(r)]) = (signs >> r) & 1 ? -1.0 : 1.0;
      if (C.determinant() > 0.0) cube.push_back(C);
    }
  }
  std::vector<Eigen::Matrix3d> turns{Eigen::Matrix3d::Identity()};
  std::vector<double> shifts{0.0};
  if (extended) {
    const double a = std::numbers::pi / 4.0;
    for (int ax = 0; ax < 3; ++ax) turns.push_back(Eigen::AngleAxisd(a, Eigen::Vector3d::Unit(ax)).toRotationMatrix());
    shifts = {0.0, -0.6, 0.6, -1.2, 1.2};  // in standard deviations along the template's long axis
  }
  const double sd = std::sqrt(std::max(tmpl.variances(0), 0.0));
  std::vector<Similarity> out;
  for (const auto& Q : turns) {
    for (const auto& C : cube) {
      const Eigen::Matrix3d R = patient.axes * C * Q * tmpl.axes.transpose();
      for (double f : shifts) {
        Similarity s;
        s.R = R;
        s.s = scale;
        const Eigen::Vector3d anchor = tmpl.centroid + f * sd * tmpl.axes.col(0);
        s.t = patient.centroid - scale * (R * anchor);
        out.push_back(s);
      }
    }
  }
  return out;
}

MultiStartResult multi_start(const IcpTarget& target, const Points& coarse, const Points& fine,
                             const std::vector<Similarity>& start_set) {
  MultiStartResult out;
  std::vector<IcpResult> tried;
  tried.reserve(start_set.size());
  for (const auto& s : start_set) {
    tried.push_back(icp_similarity(target, coarse, s, 12));
    out.iterations += tried.back().iterations;
  }
  out.starts = static_cast<int>(start_set.size());
  std::sort(tried.begin(), tried.end(), [](const IcpResult& a, const IcpResult& b) { return a.rms < b.rms; });
  const std::size_t keep = std::min<std::size_t>(tried.size(), 4);
  IcpResult best;
  best.rms = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < keep; ++i) {
    auto r = icp_similarity(target, coarse, tried[i].T, 60);
    out.iterations += r.iterations;
    if (r.rms < best.rms) best = r;
  }
  auto fine_fit = icp_similarity(target, fine, best.T, 60);
  out.iterations += fine_fit.iterations;
  out.best = fine_fit;
  return out;
}

}  // namespace osteon::registration::detail
