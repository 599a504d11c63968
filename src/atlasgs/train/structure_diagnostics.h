// Structure diagnostics of a trained run (for `atlasgs structure-stats` and the ablation tool): how
// vertical the wall surfels are, how flat and how close to their planes the floor (and ceiling)
// surfels are, against the run's learned structure and, when the scene has one, its ground-truth
// gt/structure.txt (the fair reference when comparing runs); the expected-depth error against
// gt/depth/<stem>.npy, and the rendered / GT depth ratio per GT class (gt/semantic/<stem>.png).
#pragma once

#include <torch/torch.h>

#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "atlasgs/scene/dataset.h"

namespace atlasgs {

// The ratio rendered expected depth / GT depth over the pixels with GT depth > 0, gathered per GT class
// (labels 0 wall, 1 floor, 2 ceiling, 3 other; any other value, e.g. the synth's 255 = nothing, is in
// no class). A ratio below 1 is a surface rendered in front of the GT.
class DepthRatioByClass {
 public:
  // [H, W] each: float depths, labels as integers.
  void Add(const torch::Tensor& rendered, const torch::Tensor& gt, const torch::Tensor& labels);
  // Any per-pixel value over the `valid` pixels (the percentiles are of the values, not ratios).
  void AddValues(const torch::Tensor& values, const torch::Tensor& valid, const torch::Tensor& labels);
  // {"wall": {"pixels", "median", "p10", "p90"}, "floor": ..., "ceiling": ..., "other": ...};
  // percentiles linearly interpolated between ranks (numpy's default); null for a class without pixels.
  nlohmann::json ToJson() const;

 private:
  std::array<std::vector<torch::Tensor>, kNumSemanticClasses> ratios_;
};

struct StructureDiagnosticsOptions {
  std::string split = "train";  // views for the depth error
  bool depth = true;
  double min_opacity = 0.05;    // surfels counted in the statistics
};

// Per pixel of a rendered normal map n [H, W, 3] (camera frame, unit): |n . g| for wall and other
// labels (0 for a vertical surface), 1 - |n . g| for floor and ceiling (0 when horizontal), with g the
// world `up` rotated into the camera. labels [H, W] as in DepthRatioByClass.
torch::Tensor GravityTilt(const torch::Tensor& normal_cam, const Eigen::Matrix3d& cam_from_world_rotation,
                          const Eigen::Vector3d& up, const torch::Tensor& labels);

// JSON: {"run", "iteration", "structure": [raw 5], "stats_vs_learned": {...}, "gt_structure": [5] and
// "stats_vs_gt": {...} if the scene has gt/structure.txt, "depth": {"views", "pixels",
// "mean_abs_error", "median_abs_error"} (m, over GT-valid pixels of the `split` views) if the scene
// has gt/depth/, with "ratio_by_class" (DepthRatioByClass, the same pixels) if it has gt/semantic/, and
// "target_ratio_by_class" for the anchored metric depth targets the views were trained against
// (loss.sfm_depth; where the target is valid), which tells a biased target from a loss that misses it,
// and "rendered_normal_by_class": |n . n_g| of the rendered normal per GT class with the GT gravity
// (0 for a vertical wall; floor and ceiling pixels give 1 - |n . n_g|, 0 when horizontal), over the
// pixels with alpha > 0.5}. "surfel_stats_views": the training views whose decoded surfels the
// statistics pool.
// Statistics keys: see ToJson(StructureStats) in atlanta/structure_stats.h; each statistics object
// also holds "by_contribution", the same medians weighted by each surfel's summed blend weight in the
// view it was decoded for (surfels no pixel sees drop out): the surface the views show.
nlohmann::json StructureDiagnostics(const std::filesystem::path& run_dir,
                                    const StructureDiagnosticsOptions& options = {});

}  // namespace atlasgs
