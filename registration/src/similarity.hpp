#pragma once
// The similarity stage: trimmed point-to-point ICP with scale (Umeyama's closed form, Eigen),
// from several starts. Correspondences go from the patient to the template (every patient point
// to its nearest template surface sample), so a partial scan is not pulled towards what it lacks.
#include "surface.hpp"

#include <Eigen/Core>

#include <vector>

namespace osteon::registration::detail {

struct Similarity {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double s = 1.0;
  [[nodiscard]] Eigen::Vector3d apply(const Eigen::Vector3d& v) const { return s * (R * v) + t; }
  [[nodiscard]] Eigen::Vector3d inverse(const Eigen::Vector3d& p) const { return R.transpose() * (p - t) / s; }
};

struct IcpTarget {
  const Points* samples = nullptr;        // template surface samples, template frame
  const PointIndex* index = nullptr;      // over *samples
  double min_scale = 0.5, max_scale = 2.0;
  double keep = 0.9;                      // the best fraction of pairs each iteration uses
};

struct IcpResult {
  Similarity T;
  double rms = 0.0;    // over the kept pairs, patient side units
  int iterations = 0;
};

// `patient`: points in the template's units (the unit factor applied), the scan's frame.
[[nodiscard]] IcpResult icp_similarity(const IcpTarget& target, const Points& patient, const Similarity& start,
                                       int max_iterations);

// Principal axes (columns, largest variance first, right-handed) and the centroid.
struct Principal {
  Eigen::Matrix3d axes;
  Eigen::Vector3d centroid;
  Eigen::Vector3d variances;
};
[[nodiscard]] Principal principal_axes(const Points& points);

// Starts that put the template's principal axes on the patient's in each of the 24 proper
// signed permutations; `extended` adds 45-degree turns about each axis and shifts of the
// template along its long axis (for a scan that holds only part of the bone).
[[nodiscard]] std::vector<Similarity> starts(const Principal& tmpl, const Principal& patient, double scale,
                                             bool extended);

struct MultiStartResult {
  IcpResult best;
  int starts = 0;
  int iterations = 0;
};
// Every start a few iterations on `coarse`, the best few to convergence, the best of those
// refined on `fine`.
[[nodiscard]] MultiStartResult multi_start(const IcpTarget& target, const Points& coarse, const Points& fine,
                                           const std::vector<Similarity>& starts);

}  // namespace osteon::registration::detail
