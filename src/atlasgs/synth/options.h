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

#include "atlasgs/sfm/colmap_triangulation.h"

namespace atlasgs {

enum class SynthSceneType { kRoom, kStreet };
enum class PriorNoiseLevel { kNone, kDefault, kStrong };
// Rendering realism (docs/synth.md): the default of each is today's idealised render.
enum class ImageNoiseLevel { kNone, kRealistic };  // camera model (synth/image_noise.h) or plain gamma 2.2
enum class TextureDetail { kDefault, kLow };      // synth/low_texture.h
enum class LightingMode { kSimple, kSoft };       // synth/lighting.h
enum class RealismLevel { kNone, kHigh };         // high = realistic + low + soft + colmap + handheld
// Where the SfM cloud comes from: simulated from the GT (synth/sfm.h) or triangulated by COLMAP from
// the rendered images at the known poses (sfm/colmap_triangulation.h), as real captures and the
// reference's process_colmap.py get it.
enum class SfmSource { kSimulated, kColmap };
// Room camera path (synth/trajectory.h): one loop looking across the room, or a handheld scan that
// also faces walls from close by and looks up at the ceiling. The street always uses its loop.
enum class TrajectoryKind { kLoop, kHandheld };

SynthSceneType ParseSynthSceneType(const std::string& name);  // "room" | "street"
PriorNoiseLevel ParsePriorNoiseLevel(const std::string& name);  // "none" | "default" | "strong"
ImageNoiseLevel ParseImageNoiseLevel(const std::string& name);  // "none" | "realistic"
TextureDetail ParseTextureDetail(const std::string& name);      // "default" | "low"
LightingMode ParseLightingMode(const std::string& name);        // "simple" | "soft"
RealismLevel ParseRealismLevel(const std::string& name);        // "none" | "high"
SfmSource ParseSfmSource(const std::string& name);              // "simulated" | "colmap"
TrajectoryKind ParseTrajectoryKind(const std::string& name);    // "loop" | "handheld"
std::string ToString(SynthSceneType type);
std::string ToString(PriorNoiseLevel level);
std::string ToString(ImageNoiseLevel level);
std::string ToString(TextureDetail detail);
std::string ToString(LightingMode mode);
std::string ToString(RealismLevel level);
std::string ToString(SfmSource source);
std::string ToString(TrajectoryKind kind);

// Camera model of `--image-noise realistic` (stages and formulas in synth/image_noise.h). The values
// resemble an indoor phone capture at high ISO; docs/synth.md says where each comes from.
struct ImageNoiseModel {
  double exposure_base = 1.0;          // linear gain at 0 EV
  double exposure_sigma_stops = 0.2;   // per-frame exposure: base * 2^(sigma z), z ~ N(0, 1)
  double wb_sigma = 0.03;              // per-frame red and blue gains exp(sigma z) (green 1)
  double vignetting_corner = 0.28;     // 1 - V at the image corner
  double blur_sigma_px = 0.6;          // optical Gaussian blur
  double noise_a = 8e-4;               // sensor noise variance a * s + b on the linear signal s
  double noise_b = 1e-5;

  void Validate() const;  // throws atlasgs::Error
};

// Area lights and ambient occlusion of `--lighting soft` (synth/lighting.h).
struct SoftLightingModel {
  double light_radius_m = 0.2;         // room point lights become spheres of this radius
  double sun_half_angle_deg = 0.5;     // street: the sun is a cone of this half-angle
  int shadow_rays = 2;                 // per light and shading sample
  int ao_rays = 2;                     // hemisphere rays per shading sample
  double ao_strength = 1.0;            // ambient *= 1 - strength * occluded fraction
  double room_ao_distance_m = 1.0;     // occluders farther than this do not count
  double street_ao_distance_m = 4.0;

  void Validate() const;  // throws atlasgs::Error
};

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
  TrajectoryKind trajectory = TrajectoryKind::kLoop;
  // Simulated SfM.
  int sfm_candidates_per_view = 600;     // keypoints sampled per image before track building
  double sfm_position_noise_m = 0.01;    // RMS 3D noise of the points
  double sfm_keypoint_noise_px = 0.3;    // per-axis noise of the keypoints in the other views
  double sfm_outlier_fraction = 0.02;    // points moved 0.1-0.5 m off the surface
  int sfm_min_track_length = 2;
  // A keypoint is matched into the views nearest in the sequence first and its track ends at this
  // length, as a sequential matcher's would. Without it every candidate is matched into every view:
  // tracks grow with the number of views and the model with its square (1,000 views: 2 GB of
  // images.bin). 60- and 80-view scenes have tracks of at most ~30, so the cap leaves them unchanged.
  int sfm_max_track_length = 48;
  // SfM source; with COLMAP its work folder is <out>/colmap (database, logs of every stage).
  SfmSource sfm = SfmSource::kSimulated;
  ColmapRunOptions colmap;
  // Rendering realism (defaults: today's idealised render, byte for byte).
  RealismLevel realism = RealismLevel::kNone;  // what --realism said; ApplyRealism sets these, sfm and trajectory
  ImageNoiseLevel image_noise = ImageNoiseLevel::kNone;
  TextureDetail texture = TextureDetail::kDefault;
  LightingMode lighting = LightingMode::kSimple;
  ImageNoiseModel image_noise_model;
  SoftLightingModel soft_lighting;

  // Sets `realism` and the settings it names (explicit flags are applied after it and override it).
  void ApplyRealism(RealismLevel level);
  // True when image noise, texture and lighting are all the defaults (the dataset then is today's).
  bool IsIdealRender() const;
  void Validate() const;  // throws atlasgs::Error
};

}  // namespace atlasgs
