// Pseudo-labels from geometry, for a scene without semantic priors (not in the reference, which needs
// Mask2Former's labels for every Atlanta term): wall / floor / ceiling / other from the normal and
// depth priors, the camera poses and the SfM cloud, so that the structure terms still work.
//
// 1. Gravity. Hand-held and vehicle cameras are upright (no roll): their x axes are horizontal, so
//    gravity is the direction most perpendicular to all of them (smallest eigenvector of
//    sum x x^T), oriented along the cameras' mean up (-y). Pitched cameras (a drone looking down) do
//    not change it. It is then refined on the prior normals within max_angle_deg of it: the
//    principal axis of the horizontal surfaces' normals.
// 2. Heights. The depth priors are made metric (train/depth_anchoring.h: SfM fit, propagation,
//    consensus); each pixel's height is n_g . x of its back-projected point.
// 3. The floor is the most common height of the upward-facing pixels below the cameras; the ceiling,
//    the most common height of the downward-facing pixels above at least 90 % of the cameras, if
//    they make at least min_ceiling_fraction of the pixels (else none, as outdoors). Both are taken
//    within `band` (the depth targets' own uncertainty, DepthAnchoring::relative_tolerance x the
//    median depth, at least 5 cm).
// 4. Labels: upward-facing within the band of the floor -> floor; downward-facing within the band of
//    the ceiling -> ceiling; vertical (|n . n_g| < sin(max_angle_deg)) -> wall; other surfaces ->
//    other; no valid normal -> void. A vertical face of furniture is labelled wall: what the Atlanta
//    terms need is the orientation class, and such faces are vertical. Frames without a metric target
//    get floor and ceiling from the normal alone only where no height is needed: none (horizontal
//    pixels there are "other").
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "atlasgs/scene/dataset.h"
#include "atlasgs/train/depth_anchoring.h"

namespace atlasgs {

struct GeometricLabelOptions {
  double max_angle_deg = 20;          // tolerance of "horizontal" and "vertical" normals
  double min_ceiling_fraction = 0.02; // of the sampled valid pixels, for a ceiling to exist
  int sample_stride = 4;              // pixels between the samples of the height histograms
  void Validate() const;
};

struct GeometricLabels {
  Eigen::Vector3d gravity = Eigen::Vector3d::UnitZ();  // up
  double floor_height = 0, ceiling_height = 0;         // n_g . x
  bool has_ceiling = false;
  double band = 0;                                     // metres
  int frames_with_heights = 0;                         // frames with a metric target
  // Per frame (dataset order): [H, W] labels 0 wall, 1 floor, 2 ceiling, 3 other, 255 void; empty
  // for a frame without a normal prior.
  std::vector<std::vector<uint8_t>> labels;
  std::vector<double> class_shares;  // wall, floor, ceiling, other, void over all labelled pixels
  std::string Summary() const;
};

GeometricLabels LabelFromGeometry(const Dataset& dataset, const DepthAnchoring& anchoring,
                                  const GeometricLabelOptions& options = {});

// The upright-camera gravity of step 1 (before the refinement on normals).
Eigen::Vector3d GravityFromUprightCameras(const Dataset& dataset);

}  // namespace atlasgs
