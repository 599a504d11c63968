// Metric depth targets for the training frames and a denser initial cloud (beyond the reference).
//
// loss.sfm_depth turns each frame's monocular depth prior into a metric target by a robust affine
// fit to the SfM points the frame observes (sfm_depth.h). Real captures leave many frames without
// enough points: COLMAP triangulates little on plain walls and nothing on a plain ceiling, so the
// frames that look at them stay unanchored and their surfaces drift along the rays (on an
// independently made room 22 of 70 frames were left out, and its ceiling ended ~7 % short). Two
// mechanisms use the anchored frames to reach the others:
//
// Propagation. An unanchored frame is fitted against the anchored frames' metric depth instead of
// SfM points: every anchored frame back-projects its target on a grid of cells, the points are
// projected into the unanchored frame, and a z-buffer over its cells keeps the front-most layer
// (the points within a tolerance of the nearest one; what lies behind is occluded there). Each cell
// gives one sample (mean prior depth under the points, mean metric z), the frame's own SfM points
// are added, and the same robust affine fit runs, weakly pulled towards the anchored frames' median
// scale and shift in case its samples do not determine both. Frames anchored in one round serve the
// next, until no frame changes. The tolerance is derived from the data: three times the median
// relative RMS of the SfM fits.
//
// Prior cloud. SfM leaves plain surfaces without initial anchors. Each anchored frame back-projects
// its target on a coarse grid; a point is kept when at least one other anchored frame sees it at
// the same depth (within the tolerance above), which removes flying pixels at depth edges and
// surfaces a single prior invents; the points are thinned to one per cell of the growth's middle
// level (anchor.voxel_size x growth.init_factor / growth.hierarchy_factor: the finest spacing the
// growth itself would add anchors at from a coarse start), and cells that already hold an SfM point
// are skipped.
//
// Consensus (consensus_rounds > 0). A direct fit extrapolates from where the SfM points are (the
// textured floor and furniture) to where they are not (the plain walls), and a per-image scale and
// shift cannot undo the monocular prior's low-frequency error: the anchored targets of one wall seen
// by several frames disagree by a few per cent. Each round re-fits every anchored frame against the
// other frames' targets, the points within the tolerance of its current target, and its own SfM
// points; with smooth_map the fit is a smooth affine map of the prior (sfm_depth.h) whose scale and
// shift vary over the image. Realistic room: the wall targets' p10-p90 of target / GT depth
// 0.955-1.031 -> 0.970-1.013; clean room 0.965-1.029 -> 0.981-1.012 (docs/results.md). It cannot fix
// a surface no SfM point measures and that frames agree on wrongly (a run of close-up views of one
// plain wall stays ~2.5 % short).
//
// SfM outliers. A point that frames track but whose every anchored fit rejects it (far outliers up to
// tens of metres off) is flagged, so that it does not become an anchor with a huge scale.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "atlasgs/scene/dataset.h"
#include "atlasgs/train/sfm_depth.h"

namespace atlasgs {

struct DepthAnchoringOptions {
  int min_points = 20;     // SfM points a frame needs for a direct fit; also the propagated fit's minimum
  bool propagate = true;   // anchor the remaining frames from the anchored ones
  int cell_px = 4;         // propagation: z-buffer cell size and back-projection stride (pixels)
  // A propagated fit also needs inliers in this fraction of the frame's cells with a valid prior:
  // a fit from a sliver of overlap extrapolates over the rest of the image.
  double min_cell_fraction = 0.02;
  double ridge = 0.01;     // weight of the pull towards the anchored frames' median (s, t) (AffineRidge)
  int max_rounds = 8;
  // A frame is fitted against at most this many other frames' targets (propagation and consensus):
  // those with the most of their back-projected targets in its view. Without a limit a long capture
  // costs O(frames^2): 1,000 frames of one room took 295 s on 2 threads.
  int max_pool_frames = 128;
  // Multi-view consensus: rounds of re-fitting every anchored frame against the others' targets,
  // with a smooth affine map of the prior (SmoothAffineMap) instead of one scale and shift.
  int consensus_rounds = 0;
  bool smooth_map = false;
  SmoothAffineOptions smooth;
  void Validate() const;
};

// A frame's metric depth target is its prior through the accepted fit (or smooth map). It is held as
// the fit, not as a map: computed on demand it costs no memory per frame (a float32 target was
// 1.2 MB per 640x480 frame, two sets of them while the trainer re-anchors with the floor plane).
struct FrameDepthAnchor {
  DepthAlignment fit;    // the last fit tried (the accepted one when anchored)
  SmoothAffineMap map;   // when not empty, the target's map (it refines `fit`)
  int round = -1;        // -1 not anchored, 0 by its SfM points, r >= 1 by propagation round r
  bool anchored() const { return round >= 0; }
  // The target at pixel (x, y) whose prior depth is `prior`; 0 where the prior is not positive.
  float TargetAt(int x, int y, float prior) const;
  // [H,W] the target of `frame` (the frame this anchor belongs to), TargetAt at every pixel;
  // undefined if not anchored.
  torch::Tensor Target(const Frame& frame) const;
};

struct DepthAnchoring {
  std::vector<FrameDepthAnchor> frames;  // per dataset frame (only training views are anchored)
  std::vector<char> sfm_outlier;         // per cloud point: tracked by anchored frames, kept by none
  double relative_tolerance = 0;         // front-layer / consistency tolerance (fraction of depth)
  int by_sfm = 0, by_propagation = 0, with_depth = 0;
  double median_sfm_rms = 0;  // median inlier RMS of the SfM fits (scene units)
  std::string Summary() const;
};

// Anchors the depth priors of `views` (dataset frame indices; the training views). `extra` (may be
// null; per dataset frame) adds samples to each frame's own SfM samples in every fit.
DepthAnchoring AnchorDepthPriors(const Dataset& dataset, const std::vector<int>& views,
                                 const DepthAnchoringOptions& options,
                                 const std::vector<std::vector<DepthSample>>* extra = nullptr);

// Samples of a measured floor plane n . x = floor_offset (n = up, unit) for the depth fits: at the
// pixels of a stride grid whose semantic prior says floor (probability > 0.5) and whose depth prior is
// valid, the depth where the pixel's ray meets the plane, in front of the camera and at least 10 deg
// from grazing (there a small plane error is a large depth error). At most max_samples of them, evenly
// spread over the grid, so that the plane is one more source, not the only one. Empty without
// semantic or depth priors.
std::vector<DepthSample> FloorPlaneSamples(const Frame& frame, const Eigen::Vector3d& up, double floor_offset,
                                           int stride_px, int max_samples);

struct PriorCloudOptions {
  int stride_px = 8;        // back-projection grid (pixels)
  double cell_size = 0.08;  // one point per cell (metres); the trainer derives it from the growth grid
  void Validate() const;
};

// Points back-projected from the anchored targets that another anchored frame confirms, one per
// cell (the mean of the cell's points and of their image colours), skipping cells that hold a point
// of `existing`. No tracks. `classes` (may be null) receives each point's class: the argmax of the
// confidence-weighted semantic probabilities of its pixels (-1 without semantic priors).
PointCloud PriorDepthCloud(const Dataset& dataset, const DepthAnchoring& anchoring,
                           const std::vector<Eigen::Vector3d>& existing, const PriorCloudOptions& options,
                           std::vector<int>* classes = nullptr);

}  // namespace atlasgs
