// How well a set of surfels obeys an Atlanta structure (diagnostics for runs and ablations):
// medians over the surfels labelled wall / floor / ceiling (argmax) with opacity above a threshold
// of |n . n_g| (walls; 0 = vertical), 1 - |n . n_g| (floor, ceiling; 0 = horizontal) and of the
// plane distance |mu . n_g - d| (floor, ceiling).
#pragma once

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include "atlasgs/scene/dataset.h"

namespace atlasgs {

struct StructureStats {
  int64_t walls = 0, floors = 0, ceilings = 0;
  double wall_abs_cos = 0;            // median |n . n_g| over walls
  double floor_one_minus_abs_cos = 0, floor_distance = 0;      // medians over floor surfels
  double ceiling_one_minus_abs_cos = 0, ceiling_distance = 0;  // medians over ceiling surfels (if a ceiling)
};

// means [N,3], quats [N,4] (w,x,y,z), opacities [N], semantics [N,4]. NaN where a set is empty.
// `weights` [N] >= 0, optional: weighted medians (the smallest value whose cumulative weight reaches
// half the set's total), e.g. each surfel's summed blend weight in the views, so that the statistics
// describe the surface the views see rather than every surfel decoded; surfels of weight 0 drop out
// of the set and its count.
StructureStats ComputeStructureStats(const torch::Tensor& means, const torch::Tensor& quats,
                                     const torch::Tensor& opacities, const torch::Tensor& semantics,
                                     const AtlantaStructure& structure, double min_opacity = 0.05,
                                     const torch::Tensor& weights = {});
nlohmann::json ToJson(const StructureStats& stats);

}  // namespace atlasgs
