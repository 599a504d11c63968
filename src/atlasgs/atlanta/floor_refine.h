// Photometric refinement of the floor plane (not in the reference): the floor that RANSAC finds on SfM
// or depth-prior points is as good as those points, and on a realistic capture both can be several
// centimetres off (the realistic street: COLMAP's floor 5 cm, the anchored priors' 4 cm, where the
// street protocol's road-only evaluation turns a 4 cm offset into half the F-score). The images
// themselves fix it: a textured floor seen by two posed cameras is consistent only where the plane is
// right. This sweeps the plane's offset (and then its two tilt angles) and keeps the one where the
// floor-labelled patches of each training frame, mapped onto the plane and into its nearest training
// frames, agree best (zero-mean normalised cross-correlation of grey 7 x 7 patches, robust to the
// cameras' exposure), coarse to fine, with a parabola through the best step.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "atlasgs/scene/dataset.h"

namespace atlasgs {

struct FloorRefineOptions {
  double search = 0.25;       // m: the offset is searched within the estimate +- this
  double coarse_step = 0.01;  // m, then a fine sweep at 1 mm over +- 2 coarse steps
  double max_tilt = 0.01;     // rad: the normal's two tilt angles within +- this, 1 mrad steps
  int tilt_rounds = 3;        // tilt / tilt / offset sweeps after the first offset sweeps
  int patch_radius = 3;
  int pixel_stride = 4;
  int max_frames = 24;        // reference frames, evenly spread over the given ones
  int neighbours = 2;         // each reference frame against the frames that see most of its floor patches
  double min_baseline = 0.05; // m between the two camera centres
  double min_floor_prob = 0.6;
  double min_patch_std = 0.02;    // grey levels in [0, 1]: a plain patch says nothing
  double min_ray_angle_deg = 10;  // between the ray and the plane
  double max_distance = 20;       // m along the ray
  // The best offset must beat the sweep's median score by this (1 - NCC units); else the estimate stays.
  double min_contrast = 0.05;
  void Validate() const;
};

struct FloorRefineResult {
  bool applied = false;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  double offset = 0;
  double offset_change = 0, tilt_change_deg = 0;
  double score_before = 0, score_after = 0, sweep_median = 0;  // mean 1 - NCC
  int samples = 0, pairs = 0;
  std::string note;  // why it was not applied, or a summary
};

// `up` and `floor_offset`: the floor n . x = d (n towards the cameras). `frames`: the frames it may use
// (the training frames); those without images or semantic priors are skipped.
FloorRefineResult RefineFloorPlane(const Dataset& dataset, const std::vector<int>& frames, const Eigen::Vector3d& up,
                                   double floor_offset, const FloorRefineOptions& options = {});

}  // namespace atlasgs
