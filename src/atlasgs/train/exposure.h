// Per-view colour transform for the photometric loss (beyond the reference, exposure.enabled).
// Real captures change exposure and white balance from frame to frame (auto-exposure, auto white
// balance); a model whose colours are shared by all views can only explain that with view-dependent
// colour or with extra surfels in front of the surface, and on plain walls, where the exposure change
// is most of the photometric signal, that costs geometry. Each training view gets an affine map
// c' = A c + b (3x3 + 3, initialised to the identity) applied to its rendered colour before the RGB
// loss, as in the 2024 update of 3D Gaussian Splatting (learning rate 0.01 -> 0.001 log-linear).
// The transforms and the model's colours share a gauge (any common affine map can move from one to the
// other), and left free it drifted: on the realistic 80-view room the held-out PSNR of the identity
// render fell from 23.9 to 17.1 dB. So after every step the training views' transforms are re-centred
// on the identity (their mean subtracted; a projection, not a gradient through the mean, which Adam's
// per-element scaling would blow up for the views not in the step): the model's colour is the capture's
// average exposure, and held-out views and all renders use it (A = I, b = 0).
#pragma once

#include <torch/torch.h>

#include <vector>

#include "atlasgs/model/adam.h"
#include "atlasgs/train/train_options.h"

namespace atlasgs {

class ExposureCompensation {
 public:
  ExposureCompensation() = default;  // disabled
  // One transform per frame of the dataset; frames not in `train_frames` keep the identity.
  ExposureCompensation(const ExposureOptions& options, int num_frames, const std::vector<int>& train_frames);

  bool enabled() const { return options_.enabled; }
  // `color` [H, W, 3] of frame `frame`, transformed (differentiable in both); unchanged when disabled.
  torch::Tensor Apply(int frame, const torch::Tensor& color) const;
  // The 3x4 [A | b] of a frame (for logs and tests).
  torch::Tensor Transform(int frame) const;
  // Learning rate at `progress` (iteration / iterations).
  void Prepare(double progress);
  // Adam step, then the training views' transforms re-centred so that their mean is the identity.
  void Step();

  Adam& params() { return params_; }
  void Save(torch::serialize::OutputArchive& archive) const;
  // A checkpoint without transforms (disabled or older runs) leaves them at the identity.
  void Load(torch::serialize::InputArchive& archive);

 private:
  ExposureOptions options_;
  Adam params_;                // "exposure/affine" [F, 3, 4]: [A | b] - [I | 0]
  torch::Tensor train_frames_;  // int64 indices
  std::vector<bool> is_train_;
};

}  // namespace atlasgs
