// Training losses (atlasgs-reference.md §4), as differentiable torch ops on one view.
// Image tensors are [H,W,C] float (any dtype: tests run them in double).
#pragma once

#include <torch/torch.h>

#include "atlasgs/scene/camera.h"

namespace atlasgs {

// Mean SSIM with an 11x11 Gaussian window (sigma 1.5), C1 = 0.01^2, C2 = 0.03^2, zero padding.
// One autograd node with a hand-written backward (fused_losses.cc); gradients for both inputs.
torch::Tensor Ssim(const torch::Tensor& image, const torch::Tensor& target);
// mean |a - b| over all elements (one fused pass; a and b of one shape and dtype).
torch::Tensor MeanAbsoluteError(const torch::Tensor& a, const torch::Tensor& b);
// (1 - lambda) * L1 + lambda * (1 - SSIM), lambda = 0.2 in the reference.
torch::Tensor RgbLoss(const torch::Tensor& image, const torch::Tensor& target, double lambda_dssim = 0.2);

// MiDaS scale-and-shift invariant loss with batch reduction, as the reference's
// ScaleAndShiftInvariantLoss(alpha = 0.5, scales = 4): (s, t) = argmin sum M (s D + t - D_p)^2 in
// closed form (not detached), data = sum M r^2 / (2 sum M), plus alpha * the multi-scale gradient
// term sum_{step in 1,2,4,8} [sum M_x |dx r| + sum M_y |dy r|] / sum M on r = M (s D + t - D_p)
// subsampled by step. Returns 0 (with a graph) when fewer than 2 valid pixels exist.
torch::Tensor ScaleShiftInvariantDepthLoss(const torch::Tensor& depth, const torch::Tensor& target,
                                           const torch::Tensor& mask, double alpha = 0.5, int scales = 4);

// Camera-frame points [H,W,3] of a z-depth map [H,W] at atlasgs' pixel centres (x + 0.5, y + 0.5).
torch::Tensor DepthToCameraPoints(const torch::Tensor& depth, const Intrinsics& intrinsics);

// Normals of the surface given by a z-depth map, camera frame, from central differences of the
// back-projected points: normalize((X[y+1,x] - X[y-1,x]) x (X[y,x+1] - X[y,x-1])), 1-px border = 0.
// Uses the camera's own principal point with atlasgs' pixel centres (the reference builds these
// intrinsics with cx = W/2 in integer-centre coordinates, half a pixel off its rasterizer; fixed).
// One autograd node (fused_losses.cc).
torch::Tensor DepthToNormal(const torch::Tensor& depth, const Intrinsics& intrinsics);

// Rendered normal (sum w n) normalised per pixel as the reference does: n / (|n| + 1e-5). One
// autograd node (fused_losses.cc).
torch::Tensor NormalizeRenderedNormal(const torch::Tensor& normal_sum);

// mean(1 - cos(a, b)) over the rows of [..., 3] tensors, with PyTorch's F.cosine_similarity along
// the last dim: a.b / max(|a| |b|, 1e-8). One autograd node (fused_losses.cc), gradients for both.
torch::Tensor MeanCosineDistance(const torch::Tensor& a, const torch::Tensor& b);
// mean(1 - cos(prior, rendered)) + surface_weight x mean(1 - cos(prior, surface)); no masking, as
// the reference (surface_weight 1).
torch::Tensor NormalPriorLoss(const torch::Tensor& prior, const torch::Tensor& rendered_unit,
                              const torch::Tensor& surface, double surface_weight = 1.0);
// mean(1 - <rendered_unit, surface>) (2DGS normal consistency).
torch::Tensor NormalConsistencyLoss(const torch::Tensor& rendered_unit, const torch::Tensor& surface);
// Stock 2DGS's form: mean(1 - <sum w n, alpha N>) with the rendered normal sum unnormalised and alpha
// detached, = mean(1 - alpha sum_i w_i <n_i, N>): each surfel is pulled by its blend weight, so
// surfels whose tilts cancel in the blend are still turned (the normalised form leaves them).
torch::Tensor PerSurfelNormalConsistencyLoss(const torch::Tensor& normal_sum, const torch::Tensor& surface,
                                             const torch::Tensor& alpha);

// Rendered semantics (sum w p) L1-normalised per pixel (eps 1e-8), as the reference's rend_semantic.
// One autograd node (fused_losses.cc).
torch::Tensor NormalizeRenderedSemantics(const torch::Tensor& semantic_sum);
// mean over pixels of conf * CE_soft(log clamp(S, 1e-6, 1 - 1e-6), p_gt), with PyTorch's
// cross_entropy semantics (log_softmax of the given log-probabilities). One autograd node
// (fused_losses.cc); the gradient flows to `semantics` only (target and confidence are constants).
torch::Tensor SemanticLoss(const torch::Tensor& semantics, const torch::Tensor& target_prob,
                           const torch::Tensor& confidence);

// Image-quality helpers (no gradient needed): PSNR of the mean MSE over all channels, and the
// reference's per-channel-averaged variant, on images clamped to [0,1].
double Psnr(const torch::Tensor& image, const torch::Tensor& target);
double PsnrPerChannelMean(const torch::Tensor& image, const torch::Tensor& target);

}  // namespace atlasgs
