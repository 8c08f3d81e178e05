#include "local_fit.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <vector>

namespace osteon::registration::detail {

std::optional<Points> fit_patch_affine(const Points& placed, const std::vector<std::uint32_t>& patch,
                                       const LocalTarget& target, double max_distance, int iterations) {
  Points out = placed;
  if (patch.size() < 12) return std::nullopt;
  bool fitted = false;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (auto v : patch) c += placed[v];
  c /= static_cast<double>(patch.size());
  Eigen::Matrix<double, 3, 4> A;  // p = A [v - c; 1]
  A.leftCols<3>().setIdentity();
  A.col(3) = c;
  const double max2 = max_distance * max_distance;
  std::vector<double> d2;
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
    Eigen::Matrix<double, 4, 3> B = Eigen::Matrix<double, 4, 3>::Zero();
    std::size_t used = 0;
    for (auto v : patch) {
      const Eigen::Vector4d x((placed[v] - c).x(), (placed[v] - c).y(), (placed[v] - c).z(), 1.0);
      const Eigen::Vector3d q = A * x;
      const auto hit = target.index->nearest(q);
      if (hit.squared_distance > max2 || (*target.boundary)[hit.index] != 0) continue;
      M += x * x.transpose();
      B += x * (*target.points)[hit.index].transpose();
      ++used;
    }
    if (used < 12) break;
    const Eigen::Matrix<double, 4, 3> X = M.ldlt().solve(B);
    if (!X.allFinite()) break;
    fitted = true;
    const Eigen::Matrix<double, 3, 4> next = X.transpose();
    const double change = (next - A).norm();
    A = next;
    if (change < 1e-9) break;
  }
  if (!fitted) return std::nullopt;
  for (auto v : patch) {
    const Eigen::Vector4d x((placed[v] - c).x(), (placed[v] - c).y(), (placed[v] - c).z(), 1.0);
    out[v] = A * x;
  }
  return out;
}

}  // namespace osteon::registration::detail
