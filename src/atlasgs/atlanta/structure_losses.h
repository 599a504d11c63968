// Atlanta-world structure losses of the reference (atlasgs-reference.md §4.3, §4.4) as pure,
// differentiable torch functions (any floating dtype: the tests run them in double), plus the
// "true Atlanta" wall-direction term that goes beyond the reference.
//
// `structure` is the learnable 5-vector [n_raw(3), d_f, d_c]; the gravity normal is
// n_g = n_raw / |n_raw| (normalised on use, as the reference's get_structure), floor surfels satisfy
// n_g . x = d_f and ceiling surfels n_g . x = d_c. Gradients reach all five entries.
//
// True-Atlanta wall directions (off by default, structure.wall_directions): the reference only
// asks walls to be perpendicular to gravity (|n . n_g| -> 0), so a wall may rotate freely about the
// vertical axis. An Atlanta world has a few dominant horizontal wall directions. We estimate them
// from the decoded wall surfels (ClusterWallDirections): project each wall normal onto the
// horizontal plane, take its angle modulo 180 deg (a normal and its opposite are the same wall
// direction) as a doubled angle on the circle, build an opacity-weighted circular histogram, smooth
// it, pick peaks greedily with a minimum separation and a minimum relative mass, and refine each
// peak by the weighted circular mean of the normals within a window. The directions are fixed
// between re-clusterings (not learnable: few numbers, re-estimated from the current geometry), and
// WallDirectionLoss pulls each wall surfel's normal to its nearest direction, 1 - max_k |n . d_k|,
// for surfels within an assignment angle (curved or mislabelled walls far from every direction are
// left alone).
#pragma once

#include <torch/torch.h>

#include <Eigen/Core>
#include <vector>

namespace atlasgs {

// n_g = structure[0:3] / |structure[0:3]|, [3].
torch::Tensor GravityNormal(const torch::Tensor& structure);
// Surfel normals: third column of R(q / |q|), q = (w, x, y, z), [N,4] -> [N,3].
torch::Tensor SurfelNormals(const torch::Tensor& quats);
// A 3x3 matrix as a [3,3] tensor of `dtype` (owning its data).
torch::Tensor MatrixTensor(const Eigen::Matrix3d& m, torch::Dtype dtype);
// The gravity normal in a camera frame: R_cam_from_world n_g, [3] (for the camera-frame normal maps).
torch::Tensor GravityInCamera(const torch::Tensor& structure, const Eigen::Matrix3d& cam_from_world_rotation);

// L_3D terms, unweighted (the caller multiplies by lambda_struct). Each is 0 when its set is empty.
struct Structure3dTerms {
  torch::Tensor floor, ceiling, wall;  // scalars
  int64_t num_floor = 0, num_ceiling = 0, num_wall = 0;
  torch::Tensor Total() const { return floor + ceiling + wall; }
};

// Beyond the reference (both off by default, which is the reference):
//   plane_scale > 0: the plane distance d = |mu.n_g - d_plane| enters as the Cauchy M-estimator
//     s log(1 + d / s) instead of d, and the floor/ceiling orientation term of each surfel is weighted
//     by the same estimator's weight 1 / (1 + d / s) (no gradient through it). A surfel labelled floor
//     or ceiling far from that plane (a table top, a wall patch under the ceiling, a label still wrong
//     early in training) is then neither pulled onto the plane nor turned, and does not drag the
//     learnable plane; one within s of it is pulled as before.
//   weight_walls: the wall term is weighted by the surfel's wall probability, as the floor and ceiling
//     terms are by theirs (the reference computes p_wall and leaves it unused).
struct Structure3dOptions {
  double plane_scale = 0;
  bool weight_walls = false;
};

// §4.3 on the selected surfels (select: [N] bool, e.g. radii > 0 & opacity > 0.05; undefined = all).
// Labels = argmax of semantics [N,4] (wall, floor, ceiling, other), without gradient; then
//   floor:   mean_F[(1 - |n.n_g|) p_floor] + mean_F[|mu.n_g - d_f| p_floor]
//   ceiling: mean_C[(1 - |n.n_g|) p_ceil]  + mean_C[|mu.n_g - d_c| p_ceil]   (only if use_ceiling)
//   wall:    mean_W[|n.n_g|]                (unweighted, as the reference)
// with p the surfel's own probability, not detached. use_ceiling = false is the outdoor mode (no
// ceiling plane: the reference would pull ceiling-labelled surfels to n.x = 0).
Structure3dTerms Structure3dLoss(const torch::Tensor& means, const torch::Tensor& quats,
                                 const torch::Tensor& semantics, const torch::Tensor& select,
                                 const torch::Tensor& structure, bool use_ceiling,
                                 const Structure3dOptions& options = {});

// §4.4 per pixel, on camera-frame maps: rendered unit normal [H,W,3], depth-derived normal [H,W,3],
// rendered semantics [H,W,4], gravity in the same frame [3]. With e = |n . n_g|:
//   L_wall = mean(e_r S0) + mean_interior(e_s S0),
//   L_hor  = mean((1 - e_r)(S1 + S2)) + mean_interior((1 - e_s)(S1 + S2)),
// interior = [1:-1, 1:-1]; returns lambda_wall L_wall + lambda_horizontal L_hor (unweighted by
// lambda_struct).
torch::Tensor Structure2dLoss(const torch::Tensor& normal, const torch::Tensor& surface_normal,
                              const torch::Tensor& semantics, const torch::Tensor& gravity,
                              double lambda_wall = 1.0, double lambda_horizontal = 1.0);

struct WallDirectionOptions {
  int max_directions = 4;
  double bin_deg = 1.0;              // histogram bin, in degrees of wall angle (mod 180)
  double smoothing_deg = 2.0;        // Gaussian sigma of the circular smoothing
  double min_separation_deg = 15.0;  // between two directions
  double min_peak_fraction = 0.15;   // a peak needs this fraction of the largest peak's height
  double max_vertical_cos = 0.3;     // normals with |n . n_g| above this are not used (not vertical walls)
  double window_deg = 10.0;          // refinement window around a peak
  double assign_deg = 30.0;          // WallDirectionLoss: only normals within this of a direction
  void Validate() const;
};

// Dominant horizontal wall directions (unit, perpendicular to gravity), strongest first; empty if
// no usable normal. normals [M,3] (any norm), weights [M] >= 0 (undefined = 1).
std::vector<Eigen::Vector3d> ClusterWallDirections(const torch::Tensor& normals, const torch::Tensor& weights,
                                                   const Eigen::Vector3d& gravity,
                                                   const WallDirectionOptions& options = {});

// mean over the normals within assign_deg of their nearest direction of (1 - max_k |n . d_k|);
// normals [M,3] unit, directions [K,3] unit (same dtype). 0 when nothing is assigned.
torch::Tensor WallDirectionLoss(const torch::Tensor& normals, const torch::Tensor& directions,
                                double assign_deg = 30.0);

}  // namespace atlasgs
