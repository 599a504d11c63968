// Implicit-structured Gaussians (atlasgs-reference.md §2): anchors on a sparse voxel grid, each
// with a geometry feature, a semantic feature, K offsets and 5 log-scales; four small MLPs decode
// per view the K surfels of every visible anchor.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>

#include "atlasgs/model/adam.h"
#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/dataset.h"

namespace atlasgs {

struct AnchorModelOptions {
  double voxel_size = 0.01;  // m; the reference's value
  int num_offsets = 10;      // K
  int feature_dim = 32;
  int semantic_dim = 32;
  int hidden_dim = 32;
  double min_scale = 1e-4;         // added to every decoded surfel scale
  double opacity_init_std = 1e-3;  // mlp_opacity weights ~ N(0, std)
  double opacity_init_bias = 0.1;  // mlp_opacity last bias: tanh(0.1) ~ 0.1 initial opacity
  uint64_t seed = 0;
  // The activations, centres and selection in one multi-threaded kernel with a hand-written
  // backward (model/fused_decode.h); false: the torch ops it replaces (the reference in tests).
  bool fused_decode = true;

  void Validate() const;
};

// Learning rates of the parameter groups at one iteration (the trainer computes the schedule).
struct AnchorLearningRates {
  double offset = 0, anchor_feat = 0, anchor_sem_feat = 0, scaling = 0;
  double mlp_opacity = 0, mlp_cov = 0, mlp_color = 0, mlp_sem = 0;
};

// Surfels decoded for one view (or all anchors), ready for the rasterizer. Only surfels with
// opacity > 0 exist (the reference's selection mask).
struct DecodedSurfels {
  torch::Tensor means;       // [M,3]
  torch::Tensor scales;      // [M,2]
  torch::Tensor quats;       // [M,4] (w,x,y,z), unit
  torch::Tensor opacities;   // [M] in (0,1)
  torch::Tensor colors;      // [M,3]
  torch::Tensor semantics;   // [M,4] softmax probabilities
  torch::Tensor anchor_ids;  // [M] int64, index of the parent anchor
  torch::Tensor slot_ids;    // [M] int64, anchor_id * K + k (index into per-offset statistics)
  torch::Tensor visible_anchors;  // [V] int64, anchors that passed the frustum test

  int64_t size() const { return means.defined() ? means.size(0) : 0; }
};

class AnchorModel {
 public:
  explicit AnchorModel(AnchorModelOptions options = {});

  // Anchors = unique voxels of the cloud; log-scales from the mean squared distance to the 3
  // nearest anchors; features and offsets zero; MLPs initialised as the reference does.
  void InitFromPoints(const std::vector<Eigen::Vector3d>& points);

  int64_t NumAnchors() const { return anchors_.size(0); }
  const AnchorModelOptions& options() const { return options_; }
  const torch::Tensor& anchors() const { return anchors_; }  // [N,3], frozen
  Adam& params() { return params_; }
  const Adam& params() const { return params_; }
  void SetLearningRates(const AnchorLearningRates& lr);

  // Anchors whose decoded surfels can reach the camera's image: conservative sphere-vs-frustum test
  // (radius = farthest offset reach + 3 x base scale), in front of the near plane.
  torch::Tensor VisibleAnchors(const Camera& camera, double near_plane = 0.2) const;

  // Decodes the surfels of `anchor_ids` for a view from `camera_center` (colour is view dependent).
  DecodedSurfels Decode(const torch::Tensor& anchor_ids, const Eigen::Vector3d& camera_center) const;
  DecodedSurfels DecodeForView(const Camera& camera) const;
  // Every anchor; colour uses the given viewpoint (the reference uses a random direction).
  DecodedSurfels DecodeAll(const Eigen::Vector3d& viewpoint) const;

  // Raw tanh opacities of all K offsets of every anchor, [N,K], without gradient (pruning).
  torch::Tensor RawOpacities() const;

  // Anchor surgery: keeps parameters, moments and the anchor positions consistent.
  void KeepAnchors(const torch::Tensor& keep_mask);
  void AddAnchors(const torch::Tensor& positions, const torch::Tensor& log_scales, const torch::Tensor& features,
                  const torch::Tensor& semantic_features);

  void Save(torch::serialize::OutputArchive& archive) const;
  void Load(torch::serialize::InputArchive& archive);

  // Names of the per-anchor parameters and of the MLP parameter tensors.
  static const char* const kAnchorParams[4];

 private:
  torch::Tensor Mlp(const std::string& name, const torch::Tensor& x) const;
  void AddMlp(const std::string& name, int in, int out, bool opacity_init);

  AnchorModelOptions options_;
  torch::Tensor anchors_;  // [N,3] float32
  Adam params_;
};

// Unique voxel centres round(p / voxel) * voxel (the reference's anchor initialisation).
torch::Tensor VoxelizePoints(const std::vector<Eigen::Vector3d>& points, double voxel_size);

}  // namespace atlasgs
