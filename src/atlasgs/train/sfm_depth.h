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
  double median_depth = 0;  // median metric depth of the samples
  // FitDepthPriorToPoints: the cloud index of every sample and whether the fit kept it.
  std::vector<int> point_ids;
  std::vector<char> inlier;
};

// One correspondence of a prior depth value with a metric depth (z along the optical axis), at
// pixel (x, y) of the frame (only the smooth fit below uses the position).
struct DepthSample {
  double prior, z;
  double x = 0, y = 0;
};

// A frame's affine map of its depth prior whose scale and shift vary smoothly over the image:
// z = s(x, y) * prior + t(x, y), with s and t bilinear between the nodes of a coarse grid. A global
// affine fit cannot undo the low-frequency error of a monocular depth network (the target is off by
// a few per cent in one part of the image and the other way in another); where the other frames'
// targets cover the image, this map can.
struct SmoothAffineMap {
  int nodes_x = 0, nodes_y = 0;  // 0: empty (use the frame's global fit)
  double cell_w = 1, cell_h = 1; // pixel spacing of the nodes
  std::vector<double> scale, shift;  // per node, row-major
  bool empty() const { return nodes_x == 0; }
  double Apply(double x, double y, double prior) const;
  torch::Tensor Map(const torch::Tensor& prior) const;  // [H, W], 0 where the prior is not positive
};

struct SmoothAffineOptions {
  // Node spacing as a fraction of the image's larger side: five cells across, so the map follows an
  // error of up to about two cycles per image.
  double node_spacing = 0.2;
  // Weight of the smoothness (differences of neighbouring nodes) and of the pull to the global fit,
  // each relative to the mean data weight of a node (samples / nodes): a node with samples follows
  // them, one without follows its neighbours and, far from any, the global fit.
  double smoothness = 0.05, pull = 0.01;
};

// Robust fit (least squares, then rounds dropping samples beyond 3 * 1.4826 * MAD, as
// FitDepthSamples) of the smooth map to the samples of a width x height frame, regularised towards
// `global`. Returns an empty map when the samples are too few (fewer than 4 per node on average).
SmoothAffineMap FitSmoothAffine(const std::vector<DepthSample>& samples, int width, int height,
                                const DepthAlignment& global, const SmoothAffineOptions& options = {});

// A weak pull of the fit towards a typical (scale, shift), for samples that do not determine both:
// minimises sum (s p_i + t - z_i)^2 + n * weight * ((s - scale)^2 mean(p)^2 + (t - shift)^2).
struct AffineRidge {
  double weight = 0;  // 0: plain least squares
  double scale = 1, shift = 0;
};

// The robust affine fit z = s * prior + t: least squares, then up to 8 rounds dropping samples whose
// residual exceeds max(3 * 1.4826 * MAD, 0.5 % of the median z). ok needs >= min_inliers inliers
// and s > 0. point_ids stays empty; inlier holds the kept flag per sample.
DepthAlignment FitDepthSamples(const std::vector<DepthSample>& samples, int min_inliers, const AffineRidge& ridge = {});

// The samples FitDepthPriorToPoints fits: (prior at the projection, z) of every point of the cloud
// the frame observes, with the point's index in `point_ids` (may be null).
std::vector<DepthSample> SfmDepthSamples(const Frame& frame, int frame_index, const PointCloud& points,
                                         std::vector<int>* point_ids);

// Robust fit of z = s * prior(x, y) + t over the SfM points the frame observes (its tracks when the
// cloud has tracks, otherwise every point that projects into the image in front of it; occluded
// ones are rejected as outliers). Least squares, then up to 8 rounds dropping points whose
// residual exceeds max(3 * 1.4826 * MAD, 0.5 % of the median depth). `extra` samples join the
// SfM ones (after them: point_ids and the first inlier flags are the SfM points').
DepthAlignment FitDepthPriorToPoints(const Frame& frame, int frame_index, const PointCloud& points,
                                     int min_points, const std::vector<DepthSample>& extra = {});

// Mean over mask of |depth - target| / target (target > 0 where mask is set).
torch::Tensor AnchoredDepthLoss(const torch::Tensor& depth, const torch::Tensor& target, const torch::Tensor& mask);

}  // namespace atlasgs
