// Simulated structure-from-motion cloud with tracks, as a COLMAP model.
//
// Model: in each image, keypoints are drawn with probability proportional to a corner response
// (the Shi-Tomasi minimum eigenvalue of the 5x5 structure tensor of the grey image), so textured floors and
// furniture get many points and plain walls few, as real SfM does. Each keypoint is lifted by
// casting its ray, and the 3D point is matched into every other image where it is visible (ray test:
// not occluded, inside the image, viewing angle < ~78 deg, depth ratio in [0.4, 2.5]) and detectable
// (response there >= 0.3 x the reference response, 85 % match rate). Tracks shorter than
// sfm_min_track_length are dropped. Keypoints in the matched images get sfm_keypoint_noise_px
// Gaussian noise; stored 3D points get sfm_position_noise_m RMS noise; sfm_outlier_fraction of them
// are moved 0.1-0.5 m in a random direction (they keep their tracks, so they reproject badly).
// `error` is the mean reprojection error (px) over the track; colour is the reference pixel's RGB.
#pragma once

#include <string>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/options.h"
#include "atlasgs/synth/raycaster.h"
#include "atlasgs/util/image_io.h"

namespace atlasgs {

// (H, W) corner response of an RGB8 image; 0 within 3 px of the border.
std::vector<float> CornerResponse(const ImageU8& rgb);

struct SfmStats {
  int candidates = 0;
  int points = 0;
  int outliers = 0;
  double mean_track_length = 0;
  // Simulated: by the label of the surface the point was sampled on; COLMAP: of the nearest face.
  int points_per_label[4] = {0, 0, 0, 0};
  // COLMAP only (synth/colmap_sfm.h): distances of the points to the rendered surface.
  int images_with_points = 0;
  double median_distance_m = 0, p90_distance_m = 0, max_distance_m = 0;
  int points_per_label_within_5cm[4] = {0, 0, 0, 0};
  int far_points = 0;  // more than 1 m from every surface
};

// `responses[v]` = CornerResponse(images[v]); `names[v]` the image file names.
ColmapModel SimulateSfm(const SynthScene& scene, const RayCaster& caster, const std::vector<Camera>& cameras,
                        const std::vector<ImageU8>& images, const std::vector<std::vector<float>>& responses,
                        const std::vector<std::string>& names, const SynthOptions& options, SfmStats* stats);

}  // namespace atlasgs
