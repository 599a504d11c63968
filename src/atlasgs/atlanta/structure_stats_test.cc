#include "atlasgs/atlanta/structure_stats.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>

namespace atlasgs {
namespace {

TEST(StructureStats, MediansOverLabelledOpaqueSurfels) {
  // z-up structure, floor at z = 0, ceiling at z = 3. Floor surfels at heights 0.01, 0.02, 0.03 and a
  // transparent one at 1.0; a wall tilted 10 deg from vertical and one exactly vertical; one "other".
  AtlantaStructure s;
  s.floor_offset = 0;
  s.ceiling_offset = 3;
  const Eigen::Quaterniond flat = Eigen::Quaterniond::Identity();
  const Eigen::Quaterniond wall = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond tilted = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2 - 0.1745329, Eigen::Vector3d::UnitX()));
  struct Row { double z; Eigen::Quaterniond q; double opacity; int cls; };
  const std::vector<Row> rows = {{0.01, flat, 0.9, kFloor}, {0.03, flat, 0.9, kFloor}, {0.02, flat, 0.9, kFloor},
                                 {1.0, flat, 0.01, kFloor}, {1.0, tilted, 0.9, kWall}, {1.0, wall, 0.9, kWall},
                                 {2.9, flat, 0.5, kCeiling}, {1.5, wall, 0.9, kOther}};
  std::vector<double> m, q, o, p;
  for (const auto& r : rows) {
    m.insert(m.end(), {0.5, -0.5, r.z});
    q.insert(q.end(), {r.q.w(), r.q.x(), r.q.y(), r.q.z()});
    o.push_back(r.opacity);
    for (int c = 0; c < 4; ++c) p.push_back(c == r.cls ? 0.9 : 0.03);
  }
  const int64_t n = static_cast<int64_t>(rows.size());
  const auto d = torch::kFloat64;
  const StructureStats st = ComputeStructureStats(torch::tensor(m, d).view({n, 3}), torch::tensor(q, d).view({n, 4}),
                                                  torch::tensor(o, d), torch::tensor(p, d).view({n, 4}), s);
  EXPECT_EQ(st.floors, 3);
  EXPECT_EQ(st.walls, 2);
  EXPECT_EQ(st.ceilings, 1);
  EXPECT_NEAR(st.floor_distance, 0.02, 1e-12);
  EXPECT_NEAR(st.floor_one_minus_abs_cos, 0.0, 1e-12);
  EXPECT_NEAR(st.wall_abs_cos, 0.0, 1e-9);  // lower median of {0, sin 10 deg}
  EXPECT_NEAR(st.ceiling_distance, 0.1, 1e-12);
  s.has_ceiling = false;
  const nlohmann::json j = ToJson(ComputeStructureStats(torch::tensor(m, d).view({n, 3}), torch::tensor(q, d).view({n, 4}),
                                                        torch::tensor(o, d), torch::tensor(p, d).view({n, 4}), s));
  EXPECT_TRUE(j["ceiling_median_distance"].is_null());
  EXPECT_EQ(j["floors"], 3);
}

TEST(StructureStats, WeightedMediansFollowTheWeightsAndDropUnweightedSurfels) {
  // Walls with |n . n_g| = sin(0), sin(10 deg), sin(30 deg): unweighted median sin 10 deg; weights
  // 1, 1, 5 put the weighted median on the 30-degree wall; weights 3, 1, 1 on the vertical one. A
  // floor surfel of weight 0 leaves the floor set (and its count) empty.
  AtlantaStructure s;
  s.floor_offset = 0;
  s.ceiling_offset = 3;
  const double tilts[3] = {0.0, 10.0, 30.0};
  std::vector<double> m, q, p;
  for (double t : tilts) {
    const Eigen::Quaterniond r(Eigen::AngleAxisd(M_PI / 2 - t * M_PI / 180, Eigen::Vector3d::UnitX()));
    m.insert(m.end(), {0.0, 0.0, 1.0});
    q.insert(q.end(), {r.w(), r.x(), r.y(), r.z()});
    p.insert(p.end(), {0.9, 0.03, 0.03, 0.04});
  }
  m.insert(m.end(), {0.0, 0.0, 0.01});
  q.insert(q.end(), {1.0, 0.0, 0.0, 0.0});
  p.insert(p.end(), {0.03, 0.9, 0.03, 0.04});
  const auto d = torch::kFloat64;
  const torch::Tensor means = torch::tensor(m, d).view({4, 3}), quats = torch::tensor(q, d).view({4, 4}),
                      opacities = torch::full({4}, 0.9, d), semantics = torch::tensor(p, d).view({4, 4});
  EXPECT_NEAR(ComputeStructureStats(means, quats, opacities, semantics, s).wall_abs_cos, std::sin(10 * M_PI / 180), 1e-9);
  const StructureStats heavy_tilt =
      ComputeStructureStats(means, quats, opacities, semantics, s, 0.05, torch::tensor({1.0, 1.0, 5.0, 0.0}, d));
  EXPECT_NEAR(heavy_tilt.wall_abs_cos, 0.5, 1e-9);
  EXPECT_EQ(heavy_tilt.walls, 3);
  EXPECT_EQ(heavy_tilt.floors, 0);
  EXPECT_TRUE(std::isnan(heavy_tilt.floor_distance));
  EXPECT_NEAR(ComputeStructureStats(means, quats, opacities, semantics, s, 0.05, torch::tensor({3.0, 1.0, 1.0, 1.0}, d))
                  .wall_abs_cos,
              0.0, 1e-9);
}

}  // namespace
}  // namespace atlasgs
