// `atlasgs render`: renders a trained run at its train or test views into images and per-view PSNR.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "atlasgs/train/trainer.h"
#include "atlasgs/train/view_render.h"

namespace atlasgs {

struct RenderedView {
  std::string name;
  double psnr = 0, psnr_per_channel = 0, ssim = 0;
};

struct RenderViewsReport {
  std::vector<RenderedView> views;
  double mean_psnr = 0, mean_ssim = 0;
};

// A view of a trained run as training saw it: the rasterizer's maps with the learned sky (if any)
// composited behind the surfels in `color`.
ViewMaps RenderTrainedView(const Trainer& trainer, const Frame& frame);

// Writes <out>/{rgb,depth,normal,semantic}/<stem>.png, <out>/{depth,median_depth,alpha}_npy/<stem>.npy and
// <out>/metrics.json. split = "train" | "test" (test needs a run trained with eval = true).
RenderViewsReport RenderViews(const std::filesystem::path& run_dir, const std::string& split,
                              const std::filesystem::path& out_dir);

}  // namespace atlasgs
