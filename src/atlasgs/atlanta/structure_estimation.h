// Atlanta-world structure from the SfM cloud (atlasgs-reference.md §1.4): lift the semantic
// priors onto the points, fit the floor by RANSAC (its normal is gravity), then the ceiling
// offset. Adds what the reference lacks: a robust ceiling estimate, a documented sign rule, and
// fallbacks when there is no floor (gravity from the cameras and the wall normals) or no ceiling.
#pragma once

#include <string>
#include <vector>

#include "atlasgs/atlanta/plane_ransac.h"
#include "atlasgs/scene/dataset.h"

namespace atlasgs {

// Per-point class by voting: each observing frame adds its bilinearly sampled probabilities at the
// point's projection; argmax. Observing frames are the track when known, else every frame whose
// image contains the projection in front of the camera. -1 where no frame with semantics sees it.
std::vector<int> LiftSemantics(const Dataset& dataset);

struct StructureEstimationOptions {
  PlaneRansacOptions ransac;           // 0.05 m, 100 x 1000 (the reference's budget)
  int min_floor_points = 30;           // fewer -> gravity fallback
  int min_ceiling_points = 20;         // fewer -> no ceiling (outdoor mode)
  double ceiling_inlier_band = 0.05;   // m, around the median for the robust ceiling offset
  // A ceiling lies above the cameras: one that fewer than this fraction of the camera centres are
  // below is mislabelled points (outdoors: road or facade pixels labelled "ceiling"), and ignored.
  double min_cameras_below_ceiling = 0.9;
  void Validate() const;
};

struct StructureEstimate {
  AtlantaStructure structure;
  int64_t floor_points = 0, floor_inliers = 0, ceiling_points = 0, ceiling_inliers = 0;
  int64_t wall_points = 0, other_points = 0, unlabelled_points = 0;
  // "floor RANSAC" | "floor RANSAC on the depth priors" | "wall normals + cameras" | "cameras"
  std::string gravity_source;
  std::string floor_source;    // "SfM points" | "depth priors" | "" (gravity fallback)
  std::string ceiling_source;  // "SfM points" | "depth priors" | "" (no ceiling)
  bool floor_measured = false;  // the floor (and gravity) come from a RANSAC fit to floor points
  std::vector<std::string> warnings;
};

// Points with a class each, from another source than the SfM cloud (e.g. the anchored depth priors,
// train/depth_anchoring.h), for a plane the SfM cloud has too few points of.
struct LabelledPoints {
  std::vector<Eigen::Vector3d> xyz;
  std::vector<int> classes;  // SemanticClass or -1
};

// Sign rule: n_g points up, from the floor towards the cameras (mean camera centre above the
// floor: n . c > d_f). The reference's sign(n . c) depends on where the origin is; every loss uses
// |n . n_g| or |n . x - d|, so only the consistency of (n, d_f, d_c) matters, which this keeps.
// `supplement` (may be null) gives the floor when the SfM cloud's floor points fit no plane (fewer
// than min_floor_points inliers), and the ceiling when it has fewer than min_ceiling_points
// ceiling-labelled points: real captures triangulate little on plain surfaces.
StructureEstimate EstimateStructure(const Dataset& dataset, const std::vector<int>& point_classes,
                                    const StructureEstimationOptions& options = {},
                                    const LabelledPoints* supplement = nullptr);

// Gravity without floor points: the direction most perpendicular to the wall-labelled prior normals
// (smallest eigenvector of sum n n^T, world frame) when enough exist, else the mean camera "up"
// (-y of the OpenCV camera); oriented to agree with the camera up.
Eigen::Vector3d GravityFromCamerasAndWalls(const Dataset& dataset, std::string* source);

}  // namespace atlasgs
