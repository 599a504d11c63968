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

void SynthOptions::Validate() const {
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
}

}  // namespace atlasgs
