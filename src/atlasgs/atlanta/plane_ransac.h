// Plane fitting by RANSAC (atlasgs-reference.md §5: the reference's batched fit_plane_ransac):
// `iterations` rounds of `samples_per_iteration` random triplets (with replacement), inlier if
// |distance| < threshold, best inlier count kept, then refined by the smallest eigenvector of
// sum [x,1][x,1]^T over the inliers (homogeneous least squares), normalised by |n|.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace atlasgs {

struct PlaneRansacOptions {
  double threshold = 0.05;  // m
  int iterations = 100;
  int samples_per_iteration = 1000;
  uint64_t seed = 0;
  void Validate() const;
};

struct PlaneFit {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit; plane: normal . x + offset = 0
  double offset = 0;
  int64_t inliers = 0;
  int64_t points = 0;
  bool ok = false;  // false with fewer than 3 points or a degenerate sample set
};

PlaneFit FitPlaneRansac(const std::vector<Eigen::Vector3d>& points, const PlaneRansacOptions& options = {});

}  // namespace atlasgs
