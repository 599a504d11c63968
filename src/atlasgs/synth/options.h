// Options of the synthetic Atlanta-world dataset generator (`atlasgs synth`).
//
// Simulated-prior noise model (amplitudes per level; `none` = priors equal GT exactly):
//   depth prior   d' = (s * d + b) * (1 + D(x, y)) * (1 + e),  per image s ~ U[1-a_s, 1+a_s],
//                 b ~ U[-a_b, a_b] m, D a smooth low-frequency field (a few random cosines over the
//                 image) with max |D| = a_D, e ~ N(0, sigma_d) per pixel; 0 where GT sees nothing.
//   normal prior  GT camera-frame normals blurred with a Gaussian of sigma_px (valid pixels only),
//                 renormalised, then tilted per pixel by a random angle with mean ~angle_deg, and
//                 flipped to face the camera.
//   semantics     GT labels warped by a smooth random displacement field (10 px correlation length)
//                 with an RMS of boundary_px per axis (moves class boundaries by ~2-3 px) plus random blobs of wrong labels covering
//                 ~blob_fraction of the image. Confidence is 1 far from boundaries, drops towards
//                 ~0.5 within ~3 px of a (noisy) boundary and is ~0.45 inside blobs; probabilities
//                 are p = c * onehot + (1 - c) / 4. Pixels that see nothing: class "other",
//                 confidence 0.1 (the reference's void rule).
//   default: a_s = 0.2, a_b = 0.2 m, a_D = 0.05, sigma_d = 0.01, sigma_px = 2, angle 5 deg,
//            boundary 2.5 px, blobs 5 %.   strong: all amplitudes roughly doubled.
#pragma once

#include <cstdint>
#include <string>

namespace atlasgs {

enum class SynthSceneType { kRoom, kStreet };
enum class PriorNoiseLevel { kNone, kDefault, kStrong };

SynthSceneType ParseSynthSceneType(const std::string& name);  // "room" | "street"
PriorNoiseLevel ParsePriorNoiseLevel(const std::string& name);  // "none" | "default" | "strong"
std::string ToString(SynthSceneType type);
std::string ToString(PriorNoiseLevel level);

// Amplitudes of the simulated monocular priors (see the header comment).
struct PriorNoiseModel {
  double depth_scale_range = 0;     // a_s: per-image scale in [1 - a_s, 1 + a_s]
  double depth_shift_range = 0;     // a_b: per-image shift in metres, [-a_b, a_b]
  double depth_distortion = 0;      // a_D: max relative low-frequency distortion
  double depth_noise = 0;           // sigma_d: relative per-pixel noise
  double normal_blur_sigma_px = 0;  // Gaussian blur of the GT normals
  double normal_noise_deg = 0;      // mean per-pixel angular error
  double semantic_boundary_px = 0;  // boundary displacement amplitude
  double semantic_blob_fraction = 0;  // fraction of the image in mislabelled blobs

  static PriorNoiseModel ForLevel(PriorNoiseLevel level);
  bool IsExact() const;  // all amplitudes zero
};

struct SynthOptions {
  SynthSceneType scene = SynthSceneType::kRoom;
  int num_views = 60;
  int width = 320;
  int height = 240;
  uint64_t seed = 0;
  PriorNoiseLevel prior_noise = PriorNoiseLevel::kDefault;
  double horizontal_fov_deg = 65.0;  // pinhole, square pixels, centred principal point
  int aa_grid = 2;                   // RGB = mean of aa_grid^2 stratified jittered rays per pixel
  bool tilt_gravity = true;          // random rigid transform of the whole scene (up not +z)
  // Simulated SfM.
  int sfm_candidates_per_view = 600;     // keypoints sampled per image before track building
  double sfm_position_noise_m = 0.01;    // RMS 3D noise of the points
  double sfm_keypoint_noise_px = 0.3;    // per-axis noise of the keypoints in the other views
  double sfm_outlier_fraction = 0.02;    // points moved 0.1-0.5 m off the surface
  int sfm_min_track_length = 2;

  void Validate() const;  // throws atlasgs::Error
};

}  // namespace atlasgs
