#include "atlasgs/synth/options.h"

#include "atlasgs/util/error.h"

namespace atlasgs {

SynthSceneType ParseSynthSceneType(const std::string& name) {
  if (name == "room") return SynthSceneType::kRoom;
  if (name == "street") return SynthSceneType::kStreet;
  throw Error(StrCat("synth: unknown scene '", name, "' (expected room or street)"));
}

PriorNoiseLevel ParsePriorNoiseLevel(const std::string& name) {
  if (name == "none") return PriorNoiseLevel::kNone;
  if (name == "default") return PriorNoiseLevel::kDefault;
  if (name == "strong") return PriorNoiseLevel::kStrong;
  throw Error(StrCat("synth: unknown prior noise level '", name, "' (expected none, default or strong)"));
}

ImageNoiseLevel ParseImageNoiseLevel(const std::string& name) {
  if (name == "none") return ImageNoiseLevel::kNone;
  if (name == "realistic") return ImageNoiseLevel::kRealistic;
  throw Error(StrCat("synth: unknown image noise '", name, "' (expected none or realistic)"));
}

TextureDetail ParseTextureDetail(const std::string& name) {
  if (name == "default") return TextureDetail::kDefault;
  if (name == "low") return TextureDetail::kLow;
  throw Error(StrCat("synth: unknown texture '", name, "' (expected default or low)"));
}

LightingMode ParseLightingMode(const std::string& name) {
  if (name == "simple") return LightingMode::kSimple;
  if (name == "soft") return LightingMode::kSoft;
  throw Error(StrCat("synth: unknown lighting '", name, "' (expected simple or soft)"));
}

RealismLevel ParseRealismLevel(const std::string& name) {
  if (name == "none") return RealismLevel::kNone;
  if (name == "high") return RealismLevel::kHigh;
  throw Error(StrCat("synth: unknown realism '", name, "' (expected none or high)"));
}

std::string ToString(ImageNoiseLevel level) { return level == ImageNoiseLevel::kNone ? "none" : "realistic"; }
std::string ToString(TextureDetail detail) { return detail == TextureDetail::kDefault ? "default" : "low"; }
std::string ToString(LightingMode mode) { return mode == LightingMode::kSimple ? "simple" : "soft"; }
SfmSource ParseSfmSource(const std::string& name) {
  if (name == "simulated") return SfmSource::kSimulated;
  if (name == "colmap") return SfmSource::kColmap;
  throw Error(StrCat("synth: unknown SfM source '", name, "' (expected simulated or colmap)"));
}

TrajectoryKind ParseTrajectoryKind(const std::string& name) {
  if (name == "loop") return TrajectoryKind::kLoop;
  if (name == "handheld") return TrajectoryKind::kHandheld;
  throw Error(StrCat("synth: unknown trajectory '", name, "' (expected loop or handheld)"));
}

std::string ToString(TrajectoryKind kind) { return kind == TrajectoryKind::kLoop ? "loop" : "handheld"; }

std::string ToString(SfmSource source) { return source == SfmSource::kSimulated ? "simulated" : "colmap"; }

std::string ToString(RealismLevel level) { return level == RealismLevel::kNone ? "none" : "high"; }

std::string ToString(SynthSceneType type) { return type == SynthSceneType::kRoom ? "room" : "street"; }

std::string ToString(PriorNoiseLevel level) {
  switch (level) {
    case PriorNoiseLevel::kNone: return "none";
    case PriorNoiseLevel::kDefault: return "default";
    case PriorNoiseLevel::kStrong: return "strong";
  }
  return "?";
}

PriorNoiseModel PriorNoiseModel::ForLevel(PriorNoiseLevel level) {
  PriorNoiseModel m;
  if (level == PriorNoiseLevel::kNone) return m;
  const double k = level == PriorNoiseLevel::kStrong ? 2.0 : 1.0;
  m.depth_scale_range = 0.2 * k;
  m.depth_shift_range = 0.2 * k;
  m.depth_distortion = 0.05 * k;
  m.depth_noise = 0.01 * k;
  m.normal_blur_sigma_px = 2.0 * k;
  m.normal_noise_deg = 5.0 * k;
  m.semantic_boundary_px = 2.5 * k;
  m.semantic_blob_fraction = 0.05 * k;
  return m;
}

bool PriorNoiseModel::IsExact() const {
  return depth_scale_range == 0 && depth_shift_range == 0 && depth_distortion == 0 && depth_noise == 0 &&
         normal_blur_sigma_px == 0 && normal_noise_deg == 0 && semantic_boundary_px == 0 &&
         semantic_blob_fraction == 0;
}

void ImageNoiseModel::Validate() const {
  ATLASGS_CHECK(exposure_base > 0 && exposure_sigma_stops >= 0 && exposure_sigma_stops <= 3,
                "synth: image noise exposure must be > 0 with a spread in [0, 3] stops");
  ATLASGS_CHECK(wb_sigma >= 0 && wb_sigma <= 1, "synth: image noise wb_sigma must be in [0, 1]");
  ATLASGS_CHECK(vignetting_corner >= 0 && vignetting_corner < 1, "synth: vignetting_corner must be in [0, 1)");
  ATLASGS_CHECK(blur_sigma_px >= 0 && blur_sigma_px <= 10, "synth: blur_sigma_px must be in [0, 10]");
  ATLASGS_CHECK(noise_a >= 0 && noise_b >= 0, "synth: sensor noise a and b must be >= 0");
}

void SoftLightingModel::Validate() const {
  ATLASGS_CHECK(light_radius_m >= 0 && sun_half_angle_deg >= 0 && sun_half_angle_deg < 45,
                "synth: soft lighting light radius must be >= 0 and the sun half-angle in [0, 45) deg");
  ATLASGS_CHECK(shadow_rays >= 1 && shadow_rays <= 64 && ao_rays >= 0 && ao_rays <= 64,
                "synth: soft lighting needs 1-64 shadow rays and 0-64 AO rays per sample");
  ATLASGS_CHECK(ao_strength >= 0 && ao_strength <= 1 && room_ao_distance_m > 0 && street_ao_distance_m > 0,
                "synth: ao_strength must be in [0, 1] and the AO distances > 0");
}

void SynthOptions::ApplyRealism(RealismLevel level) {
  realism = level;
  const bool high = level == RealismLevel::kHigh;
  image_noise = high ? ImageNoiseLevel::kRealistic : ImageNoiseLevel::kNone;
  texture = high ? TextureDetail::kLow : TextureDetail::kDefault;
  lighting = high ? LightingMode::kSoft : LightingMode::kSimple;
  sfm = high ? SfmSource::kColmap : SfmSource::kSimulated;
  trajectory = high ? TrajectoryKind::kHandheld : TrajectoryKind::kLoop;
}

bool SynthOptions::IsIdealRender() const {
  return image_noise == ImageNoiseLevel::kNone && texture == TextureDetail::kDefault &&
         lighting == LightingMode::kSimple;
}

void SynthOptions::Validate() const {
  if (sfm == SfmSource::kColmap) colmap.Validate();
  image_noise_model.Validate();
  soft_lighting.Validate();
  ATLASGS_CHECK(num_views >= 1 && num_views <= 100000, "synth: --views must be in [1, 100000], got ", num_views);
  ATLASGS_CHECK(width >= 8 && height >= 8 && width <= 8192 && height <= 8192,
                "synth: image size must be in [8, 8192], got ", width, "x", height);
  ATLASGS_CHECK(horizontal_fov_deg > 10 && horizontal_fov_deg < 150,
                "synth: horizontal FoV must be in (10, 150) degrees, got ", horizontal_fov_deg);
  ATLASGS_CHECK(aa_grid >= 1 && aa_grid <= 8, "synth: aa_grid must be in [1, 8], got ", aa_grid);
  ATLASGS_CHECK(sfm_candidates_per_view >= 0, "synth: sfm_candidates_per_view must be >= 0");
  ATLASGS_CHECK(sfm_position_noise_m >= 0 && sfm_keypoint_noise_px >= 0, "synth: SfM noise must be >= 0");
  ATLASGS_CHECK(sfm_outlier_fraction >= 0 && sfm_outlier_fraction <= 1,
                "synth: sfm_outlier_fraction must be in [0, 1]");
  ATLASGS_CHECK(sfm_min_track_length >= 2, "synth: sfm_min_track_length must be >= 2");
  ATLASGS_CHECK(sfm_max_track_length >= sfm_min_track_length,
                "synth: sfm_max_track_length must be >= sfm_min_track_length (", sfm_min_track_length, "), got ",
                sfm_max_track_length);
}

}  // namespace atlasgs
