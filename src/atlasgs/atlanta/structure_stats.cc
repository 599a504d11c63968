#include "atlasgs/atlanta/structure_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "atlasgs/atlanta/structure_losses.h"

namespace atlasgs {
namespace {

// Median (the lower middle element for an even count, as torch::median) or, with weights, the
// smallest value whose cumulative weight reaches half the total; NaN when empty.
double Median(const torch::Tensor& v, const torch::Tensor& w) {
  if (v.numel() == 0) return std::numeric_limits<double>::quiet_NaN();
  if (!w.defined()) return v.median().item<double>();
  const auto [sorted, order] = v.sort();
  const torch::Tensor cumulative = w.index_select(0, order).cumsum(0);
  const torch::Tensor half = cumulative[-1] * 0.5;
  const int64_t at = (cumulative < half).sum().item<int64_t>();
  return sorted[std::min(at, v.numel() - 1)].item<double>();
}

// The weights of the set `mask` (undefined without weights).
torch::Tensor Select(const torch::Tensor& w, const torch::Tensor& mask) { return w.defined() ? w.index({mask}) : w; }

}  // namespace

StructureStats ComputeStructureStats(const torch::Tensor& means, const torch::Tensor& quats,
                                     const torch::Tensor& opacities, const torch::Tensor& semantics,
                                     const AtlantaStructure& s, double min_opacity, const torch::Tensor& weights) {
  torch::NoGradGuard g;
  torch::Tensor keep = opacities.detach().reshape({-1}).to(torch::kFloat64) > min_opacity;
  torch::Tensor w;
  if (weights.defined()) {
    w = weights.detach().reshape({-1}).to(torch::kFloat64);
    keep = keep & (w > 0);
  }
  const torch::Tensor label = semantics.detach().argmax(1);
  const Eigen::Vector3d n = s.gravity_normal.normalized();
  const torch::Tensor ng = torch::tensor({n.x(), n.y(), n.z()}, torch::kFloat64);
  const torch::Tensor cosine = torch::matmul(SurfelNormals(quats.detach().to(torch::kFloat64)), ng).abs();
  const torch::Tensor height = torch::matmul(means.detach().to(torch::kFloat64), ng);
  StructureStats st;
  const torch::Tensor walls = keep & (label == kWall), floors = keep & (label == kFloor),
                      ceilings = keep & (label == kCeiling);
  st.walls = walls.sum().item<int64_t>();
  st.floors = floors.sum().item<int64_t>();
  st.ceilings = ceilings.sum().item<int64_t>();
  st.wall_abs_cos = Median(cosine.index({walls}), Select(w, walls));
  st.floor_one_minus_abs_cos = Median(1 - cosine.index({floors}), Select(w, floors));
  st.floor_distance = Median((height.index({floors}) - s.floor_offset).abs(), Select(w, floors));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  st.ceiling_one_minus_abs_cos = Median(1 - cosine.index({ceilings}), Select(w, ceilings));
  st.ceiling_distance = s.has_ceiling ? Median((height.index({ceilings}) - s.ceiling_offset).abs(), Select(w, ceilings)) : nan;
  return st;
}

nlohmann::json ToJson(const StructureStats& s) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"walls", s.walls},
          {"floors", s.floors},
          {"ceilings", s.ceilings},
          {"wall_median_abs_cos", num(s.wall_abs_cos)},
          {"floor_median_one_minus_abs_cos", num(s.floor_one_minus_abs_cos)},
          {"floor_median_distance", num(s.floor_distance)},
          {"ceiling_median_one_minus_abs_cos", num(s.ceiling_one_minus_abs_cos)},
          {"ceiling_median_distance", num(s.ceiling_distance)}};
}

}  // namespace atlasgs
