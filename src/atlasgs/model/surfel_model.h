// Explicit 2D Gaussian surfels (2DGS, building-blocks.md A1, A8): the ablation's "2DGS + priors"
// row. Independent surfels with position, SH colour (degree up to 3), log-scales, quaternion,
// logit opacity and per-surfel semantic logits; clone/split/prune densification and opacity reset.
#pragma once

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include "atlasgs/model/adam.h"
#include "atlasgs/model/anchor_model.h"  // DecodedSurfels
#include "atlasgs/scene/camera.h"

namespace atlasgs {

struct SurfelModelOptions {
  int max_sh_degree = 3;
  double initial_opacity = 0.1;
  double percent_dense = 0.01;       // clone if max scale <= percent_dense x extent, else split
  double grad_threshold = 2e-4;      // mean |g2D| (NDC units) to densify
  double min_opacity = 0.05;         // prune below
  double max_screen_radius = 20;     // px; prune above (after the first opacity reset)
  double max_world_scale = 0.1;      // x extent; prune above (after the first opacity reset)
  double opacity_reset_value = 0.01;
  uint64_t seed = 0;
  void Validate() const;
};

struct SurfelLearningRates {
  double position = 0, features_dc = 0, features_rest = 0, opacity = 0, scaling = 0, rotation = 0, semantic = 0;
};

class SurfelModel {
 public:
  explicit SurfelModel(SurfelModelOptions options = {});

  void InitFromPoints(const std::vector<Eigen::Vector3d>& xyz, const std::vector<Eigen::Vector3f>& rgb);
  int64_t NumSurfels() const { return params_.Param("xyz").size(0); }
  Adam& params() { return params_; }
  const Adam& params() const { return params_; }
  void SetLearningRates(const SurfelLearningRates& lr);
  void SetActiveShDegree(int degree) { active_sh_degree_ = std::min(degree, options_.max_sh_degree); }
  int active_sh_degree() const { return active_sh_degree_; }

  // Every surfel (the rasterizer culls what the camera cannot see); slot_ids index the surfels.
  DecodedSurfels Decode(const Eigen::Vector3d& camera_center) const;

  void ResetStats();
  void AccumulateStats(const torch::Tensor& radii, const torch::Tensor& means2d_grad);
  // 2DGS densify_and_prune: clone small / split large high-gradient surfels, prune transparent ones
  // (and, when prune_big, huge ones). Returns (cloned, split, pruned).
  std::array<int64_t, 3> DensifyAndPrune(double extent, bool prune_big);
  void ResetOpacity();

  void Save(torch::serialize::OutputArchive& archive) const;
  void Load(torch::serialize::InputArchive& archive);

  static constexpr const char* kParams[7] = {"xyz", "features_dc", "features_rest", "scaling",
                                             "rotation", "opacity", "semantic"};

 private:
  void AppendSurfels(const std::map<std::string, torch::Tensor>& rows);
  void KeepSurfels(const torch::Tensor& keep_mask);
  void RegisterEmpty(int64_t n);

  SurfelModelOptions options_;
  Adam params_;
  int active_sh_degree_ = 0;
  torch::Tensor grad_accum_, grad_denom_, max_radii_;  // [N]
  at::Generator generator_;
};

// Real spherical harmonics colour: sum_l<=degree c_lm Y_lm(dir) + 0.5, clamped at 0 (3DGS/2DGS).
// sh: [N, 16, 3] (DC first), dirs: [N,3] unit.
torch::Tensor EvaluateSh(int degree, const torch::Tensor& sh, const torch::Tensor& dirs);

}  // namespace atlasgs
