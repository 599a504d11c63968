// Wall planes: beyond the reference's Atlanta prior, which asks walls to be vertical
// (|n . n_g| -> 0) but not flat. A plain wall seen by monocular depth priors alone bends with their
// low-frequency error (a few cm over a wall), and the multi-view fit only averages the bends of the
// frames that see it. An Atlanta world's walls are vertical planes: we find them in the current
// wall surface and pull each wall surfel (3D) and each rendered wall pixel (2D) onto the plane it
// already lies near, as the reference does for the floor and the ceiling.
//
// Planes (ClusterWallPlanes), by sequential RANSAC of vertical planes on points with normals (the
// rendered wall pixels of a few training views, or wall surfels): each hypothesis is the vertical
// plane through a random row with that row's horizontal normal, scored by the weight of the rows
// within hypothesis_m of it whose normal is within assign_deg; the best is refined twice on the
// rows near it: direction of least spread of their horizontal positions (weighted PCA), weighted
// median offset, and a tolerance of tolerance_sigmas x the robust spread (1.4826 MAD) of their
// offsets, bounded to [min_distance_m, max_distance_m]: it adapts to how far the current surface
// scatters about that wall. The rows within the tolerance are removed and the next plane is
// sought, until one gathers less than min_support of the total weight. The directions come with
// the planes, so walls at any angle (non-Manhattan rooms, facades) are handled alike.
//
// Losses: a surfel (pixel) is assigned to the plane whose direction its normal is within assign_deg
// of and whose offset it is within that plane's tolerance of (the nearest such plane); others (a
// shelf front, a corner blend, a mislabelled patch) are left alone.
//   3D: mean over assigned surfels of (1 - |n . d_k|) + |d_k . mu - o_k|   (the floor term's form)
//   2D: mean over assigned pixels of |d_k . x - o_k| / z, x the expected-depth point of the pixel,
//       z its depth (relative, as the anchored depth term, so that it does not grow with the scene).
#pragma once

#include <torch/torch.h>

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace atlasgs {

struct WallPlane {
  Eigen::Vector3d normal;  // unit, horizontal (a wall direction)
  double offset = 0;       // normal . x = offset on the plane
  double tolerance = 0;    // assignment distance [m]
  double support = 0;      // fraction of the wall weight that voted for it within the tolerance
};

struct WallPlaneOptions {
  double assign_deg = 30;         // a row's normal within this of the plane's normal
  double max_vertical_cos = 0.3;  // rows with |n . g| above this are not walls
  double hypothesis_m = 0.05;     // inlier distance when scoring hypotheses
  double min_distance_m = 0.02, max_distance_m = 0.15;  // tolerance bounds; max: the refinement window
  double tolerance_sigmas = 3;
  double min_support = 0.02;      // of the total weight
  int max_planes = 16;
  int hypotheses = 300;
  int score_rows = 20000;         // subsample hypotheses are scored on
  uint64_t seed = 0;              // fixed: the same rows give the same planes (resume stays bit for bit)
  void Validate() const;
};

// Planes of wall points: means [M,3], normals [M,3] (any norm), weights [M] >= 0 (undefined = 1),
// gravity (up or down). Strongest first; empty without usable rows.
std::vector<WallPlane> ClusterWallPlanes(const torch::Tensor& means, const torch::Tensor& normals,
                                         const torch::Tensor& weights, const Eigen::Vector3d& gravity,
                                         const WallPlaneOptions& options = {});

// Planes as a tensor [K,5] (normal, offset, tolerance) of `dtype`, for the losses.
torch::Tensor WallPlaneTensor(const std::vector<WallPlane>& planes, torch::Dtype dtype);

// The 3D term on wall surfels: means [M,3], unit normals [M,3], planes [K,5]. 0 when none is assigned.
torch::Tensor WallPlaneLoss3d(const torch::Tensor& means, const torch::Tensor& normals, const torch::Tensor& planes,
                              double assign_deg = 30);

// The 2D term on one view: camera-frame points [H,W,3] of the rendered depth, rendered unit normals
// [H,W,3], wall mask [H,W] bool, planes already in the camera frame [K,5]. 0 when none is assigned.
// relative_tolerance > 0: a pixel at depth z is also assigned within relative_tolerance x z of a
// plane (the depth targets' own uncertainty: a wall patch that the anchored priors put a few cm off
// stays outside a flat wall's tolerance otherwise, and is never pulled back).
torch::Tensor WallPlaneLoss2d(const torch::Tensor& points, const torch::Tensor& normals, const torch::Tensor& wall,
                              const torch::Tensor& planes, double assign_deg = 30, double relative_tolerance = 0);

// The offset g . x of a horizontal plane (floor or ceiling) in a rendered surface: the weighted
// median of g . x over the rows (means [M,3], normals [M,3], weights [M]) whose normal is within
// assign_deg of +-gravity, taken again twice over the rows within 3 robust sigmas of the last one
// (one-sided outliers bias a plain median). A median, not a mean or a plane fit: furniture tops and
// mislabelled patches among the rows are outliers, and the normal is the gravity already. nullopt
// when the rows that qualify are fewer than min_rows.
std::optional<double> HorizontalPlaneOffset(const torch::Tensor& means, const torch::Tensor& normals,
                                            const torch::Tensor& weights, const Eigen::Vector3d& gravity,
                                            double assign_deg = 30, int min_rows = 100);

// World planes [K,5] to a camera frame x_c = R x + t: n_c = R n, o_c = o + n_c . t.
torch::Tensor WallPlanesInCamera(const torch::Tensor& planes, const Eigen::Matrix3d& rotation,
                                 const Eigen::Vector3d& translation);

}  // namespace atlasgs
