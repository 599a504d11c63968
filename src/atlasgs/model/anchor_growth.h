// Anchor growing and pruning (atlasgs-reference.md §2.4, Scaffold-GS adjust_anchor with AtlasGS'
// changes): gradient statistics per (anchor, offset), multi-level growth on coarser-to-finer
// grids, pruning of anchors whose K opacities are all tiny.
#pragma once

#include <torch/torch.h>

#include <random>
#include <vector>

#include "atlasgs/model/anchor_model.h"

namespace atlasgs {

struct AnchorGrowthOptions {
  double grad_threshold = 2e-4;     // tau for level 0, in the rasterizer's means2d units (NDC)
  int update_depth = 3;             // levels
  int hierarchy_factor = 4;         // thresholds grow by factor/2 per level, cells shrink by factor
  int init_factor = 16;             // level-0 cell = voxel * init_factor
  int interval = 100;               // iterations between densify calls
  double success_threshold = 0.5;   // offsets need > interval * success * 0.5 visits (25) to grow
  double min_opacity = 0.005;       // prune: every raw tanh opacity of the anchor below this ...
  // ... and the anchor counted more than interval * success visits (50) since the last reset.
  double max_base_log_scale = 0.05;  // clamp of the base surfel log-scale at every call
  // The reference (Scaffold-GS) skips levels 1.. when level 0 adds nothing; kept for fidelity.
  bool skip_finer_levels_if_coarse_empty = true;
  // Anchor budget (not in the reference): growth stops adding anchors at this count, and when a call
  // would pass it, the new cells whose candidates have the largest gradient are kept. 0 = no limit;
  // < 0 = the trainer's default, one anchor per `pixels_per_anchor` training pixels (the anchors a
  // scene needs scale with how much of it the images show; an outdoor scene without the budget grew
  // 340k anchors into its sky and background).
  int64_t max_anchors = -1;
  double pixels_per_anchor = 64;

  void Validate() const;
};

// Accumulated per (anchor, offset) screen-gradient norms and visit counts, per anchor visit counts.
class AnchorGrowthStats {
 public:
  void Reset(int64_t num_anchors, int num_offsets);
  // One training view: every anchor's visit count +1 (the reference counts all anchors, not only
  // the visible ones); for each decoded surfel with radius > 0 add ||means2d grad|| and 1.
  void Accumulate(const DecodedSurfels& surfels, const torch::Tensor& radii, const torch::Tensor& means2d_grad);

  torch::Tensor offset_grad_accum;  // [N*K] float64
  torch::Tensor offset_visits;      // [N*K] float64
  torch::Tensor anchor_visits;      // [N] float64
  int num_offsets = 0;
};

struct GrowthReport {
  int64_t added = 0, pruned = 0, anchors_after = 0;
  int64_t over_budget = 0;  // new cells left out because of max_anchors
  int64_t added_per_level[8] = {0};
};

GrowthReport GrowAndPruneAnchors(AnchorModel& model, AnchorGrowthStats& stats, const AnchorGrowthOptions& options,
                                 std::mt19937_64& rng);

// The growth step's random selection of n slots: for each, whether a uniform draw in [0, 1) exceeds
// keep_below (a power of two below 1). The same decisions from the same stream as
// `std::uniform_real_distribution<double>(0, 1)(rng) > keep_below`, without its per-draw work.
std::vector<uint8_t> LuckyDraws(std::mt19937_64& rng, int64_t n, double keep_below);

}  // namespace atlasgs
