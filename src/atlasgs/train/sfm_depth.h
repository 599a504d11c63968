// Metric anchoring of the monocular depth prior by the SfM points (beyond the reference).
//
// Why: the reference's depth loss is scale-and-shift invariant per image, so a plain wall may sit
// anywhere along the rays as long as its depth map stays an affine image of the prior; on the
// untextured walls and ceiling of an indoor scene no photometric error fixes it either. On the
// synth room the walls ended ~5 % and the ceiling ~7 % short of the truth after 3000 iterations.
// The SfM points are metric (in the scene's frame) and every image sees some of them, also on the
// furniture, so one robust affine fit per image, z_sfm ~ s * d_prior + t, turns the prior into a
// metric target. The loss is then the mean relative L1 |D - (s d + t)| / (s d + t) over valid
// pixels (robust to the prior's remaining low-frequency error and to occlusion edges).
#pragma once

#include <torch/torch.h>

#include <vector>

#include "atlasgs/scene/dataset.h"

namespace atlasgs {

struct DepthAlignment {
  bool ok = false;       // false: too few points, or a non-positive scale; the frame is not anchored
  double scale = 1, shift = 0;
  int points = 0;        // SfM points with a valid prior depth at their projection
  int inliers = 0;       // points kept by the robust fit
  double rms = 0;        // RMS residual over the inliers (scene units)
};

// Robust fit of z = s * prior(x, y) + t over the SfM points the frame observes (its tracks when the
// cloud has tracks, otherwise every point that projects into the image in front of it; occluded
// ones are rejected as outliers). Least squares, then up to 8 rounds dropping points whose
// residual exceeds max(3 * 1.4826 * MAD, 0.5 % of the median depth).
DepthAlignment FitDepthPriorToPoints(const Frame& frame, int frame_index, const PointCloud& points,
                                     int min_points);

// Mean over mask of |depth - target| / target (target > 0 where mask is set).
torch::Tensor AnchoredDepthLoss(const torch::Tensor& depth, const torch::Tensor& target, const torch::Tensor& mask);

}  // namespace atlasgs
