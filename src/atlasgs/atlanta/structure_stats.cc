#include "atlasgs/atlanta/structure_stats.h"

#include <cmath>
#include <limits>

#include "atlasgs/atlanta/structure_losses.h"

namespace atlasgs {
namespace {

// Median (the lower middle element for an even count, as torch::median); NaN when empty.
double Median(const torch::Tensor& v) {
  return v.numel() == 0 ? std::numeric_limits<double>::quiet_NaN() : v.median().item<double>();
}

}  // namespace

StructureStats ComputeStructureStats(const torch::Tensor& means, const torch::Tensor& quats,
                                     const torch::Tensor& opacities, const torch::Tensor& semantics,
                                     const AtlantaStructure& s, double min_opacity) {
  torch::NoGradGuard g;
  const torch::Tensor keep = opacities.detach().reshape({-1}).to(torch::kFloat64) > min_opacity;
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
  st.wall_abs_cos = Median(cosine.index({walls}));
  st.floor_one_minus_abs_cos = Median(1 - cosine.index({floors}));
  st.floor_distance = Median((height.index({floors}) - s.floor_offset).abs());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  st.ceiling_one_minus_abs_cos = Median(1 - cosine.index({ceilings}));
  st.ceiling_distance = s.has_ceiling ? Median((height.index({ceilings}) - s.ceiling_offset).abs()) : nan;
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
