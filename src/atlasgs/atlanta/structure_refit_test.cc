#include "atlasgs/atlanta/structure_refit.h"

#include <gtest/gtest.h>

#include <random>

namespace atlasgs {
namespace {

const auto kD = torch::TensorOptions().dtype(torch::kFloat64);

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

// Decoded-like surfels of a tilted room: floor n.x = d_f, ceiling n.x = d_c (jittered by 3 mm), walls,
// clutter, transparent floor-labelled outliers (opacity <= 0.2) and a few mislabelled points.
struct Room {
  torch::Tensor means, opacities, semantics;
};

Room MakeRoom(const Eigen::Vector3d& n, double d_f, double d_c, int floor_count, int ceiling_count, uint64_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(-2, 2);
  std::normal_distribution<double> jitter(0, 0.003);
  const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
  std::vector<double> m, o, s;
  auto add = [&](const Eigen::Vector3d& x, double opacity, int cls) {
    m.insert(m.end(), {x.x(), x.y(), x.z()});
    o.push_back(opacity);
    for (int c = 0; c < 4; ++c) s.push_back(c == cls ? 0.7 : 0.1);
  };
  for (int i = 0; i < floor_count; ++i) add(uni(rng) * a + uni(rng) * b + (d_f + jitter(rng)) * n, 0.8, kFloor);
  for (int i = 0; i < ceiling_count; ++i) add(uni(rng) * a + uni(rng) * b + (d_c + jitter(rng)) * n, 0.6, kCeiling);
  for (int i = 0; i < 300; ++i) add(2 * a + uni(rng) * b + (d_f + 1 + 0.5 * uni(rng)) * n, 0.9, kWall);
  // Transparent floor-labelled surfels far off the plane: must be ignored (opacity <= 0.2).
  for (int i = 0; i < 200; ++i) add(uni(rng) * a + uni(rng) * b + (d_f + 0.5 + 0.2 * uni(rng)) * n, 0.15, kFloor);
  // Opaque mislabelled floor surfels (RANSAC outliers) and ceiling outliers (median band).
  for (int i = 0; i < std::min(floor_count, 40); ++i) add(uni(rng) * a + uni(rng) * b + (d_f + 0.6 + 0.2 * uni(rng)) * n, 0.9, kFloor);
  for (int i = 0; i < std::min(ceiling_count, 10); ++i) add(uni(rng) * a + (d_f + 0.3) * n, 0.9, kCeiling);
  const int64_t k = static_cast<int64_t>(o.size());
  return {torch::tensor(m, kD).view({k, 3}).to(torch::kFloat32), torch::tensor(o, kD).to(torch::kFloat32),
          torch::tensor(s, kD).view({k, 4}).to(torch::kFloat32)};
}

TEST(StructureRefit, RecoversAKnownPlaneAndKeepsTheNormalUnlessUpdateFull) {
  const Eigen::Vector3d n = Eigen::Vector3d(0.05, -0.1, 1).normalized();
  const double d_f = -0.4, d_c = 2.1;
  const Room room = MakeRoom(n, d_f, d_c, 1500, 800, 1);
  const Eigen::Vector3d cameras = 1.2 * n + Eigen::Vector3d(0.3, 0.2, 0);  // above the floor
  AtlantaStructure current;
  current.gravity_normal = Eigen::AngleAxisd(2.0 * M_PI / 180, n.unitOrthogonal()) * n;  // 2 deg off
  current.floor_offset = 0;
  current.ceiling_offset = 0;
  current.has_ceiling = false;

  StructureRefitOptions opt;
  opt.ransac.iterations = 20;
  opt.update_full = true;
  const StructureRefit full = RefitStructure(room.means, room.opacities, room.semantics, current, cameras, opt);
  ASSERT_TRUE(full.refitted);
  EXPECT_LT(AngleDeg(full.structure.gravity_normal, n), 0.5);
  EXPECT_NEAR(full.structure.floor_offset, d_f, 0.01);
  EXPECT_TRUE(full.structure.has_ceiling);
  EXPECT_NEAR(full.structure.ceiling_offset, d_c, 0.01);
  EXPECT_EQ(full.floor_surfels, 1540);

  opt.update_full = false;
  const StructureRefit keep = RefitStructure(room.means, room.opacities, room.semantics, current, cameras, opt);
  ASSERT_TRUE(keep.refitted);
  EXPECT_LT((keep.structure.gravity_normal - current.gravity_normal).norm(), 1e-12);
  EXPECT_LT(AngleDeg(keep.fitted_normal, n), 0.5);
  // Offsets along the kept normal: the mean height of the floor inliers / ceiling band along it.
  double floor_h = 0, ceil_h = 0;
  const Eigen::Vector3d g = current.gravity_normal;
  // Centred square floor: mean of g.x over it is d_f n.g (the in-plane mean is ~0).
  floor_h = d_f * n.dot(g);
  ceil_h = d_c * n.dot(g);
  EXPECT_NEAR(keep.structure.floor_offset, floor_h, 0.02);
  EXPECT_NEAR(keep.structure.ceiling_offset, ceil_h, 0.02);
}

TEST(StructureRefit, SignRulePointsFromTheFloorToTheCameras) {
  const Eigen::Vector3d n = Eigen::Vector3d(0, 0, 1);
  const Room room = MakeRoom(n, 1.0, 3.5, 600, 300, 2);
  StructureRefitOptions opt;
  opt.ransac.iterations = 10;
  opt.update_full = true;
  // Cameras at z = 2.5, between floor (1.0) and ceiling (3.5), origin below the floor.
  const StructureRefit r = RefitStructure(room.means, room.opacities, room.semantics, {}, Eigen::Vector3d(0, 0, 2.5), opt);
  ASSERT_TRUE(r.refitted);
  EXPECT_GT(r.structure.gravity_normal.z(), 0.99);
  EXPECT_NEAR(r.structure.floor_offset, 1.0, 0.01);
  EXPECT_NEAR(r.structure.ceiling_offset, 3.5, 0.01);
}

TEST(StructureRefit, NoFloorKeepsCurrentAndNoCeilingIsOutdoorMode) {
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  AtlantaStructure current;
  current.gravity_normal = Eigen::Vector3d(0, 0.1, 1).normalized();
  current.floor_offset = 0.25;
  current.ceiling_offset = 2.0;
  current.has_ceiling = true;
  StructureRefitOptions opt;
  opt.ransac.iterations = 10;
  // No floor surfel at all: the current structure stays, with a warning.
  const Room walls_only = MakeRoom(n, 0, 2, 0, 0, 3);
  // (it still holds 200 floor-labelled surfels with opacity 0.15: below the 0.2 cut).
  const StructureRefit a = RefitStructure(walls_only.means, walls_only.opacities, walls_only.semantics, current,
                                          Eigen::Vector3d(0, 0, 1), opt);
  EXPECT_FALSE(a.refitted);
  EXPECT_EQ(a.floor_surfels, 0);
  EXPECT_FALSE(a.warnings.empty());
  EXPECT_EQ(a.structure.gravity_normal, current.gravity_normal);
  EXPECT_EQ(a.structure.floor_offset, 0.25);
  EXPECT_TRUE(a.structure.has_ceiling);
  // Empty input.
  const StructureRefit e = RefitStructure(torch::zeros({0, 3}), torch::zeros({0}), torch::zeros({0, 4}), current,
                                          Eigen::Vector3d(0, 0, 1), opt);
  EXPECT_FALSE(e.refitted);
  // A floor but no ceiling surfel: refit, ceiling off.
  const Room street = MakeRoom(n, -0.1, 0, 800, 0, 4);
  const StructureRefit b = RefitStructure(street.means, street.opacities, street.semantics, current,
                                          Eigen::Vector3d(0, 0, 1.5), opt);
  ASSERT_TRUE(b.refitted);
  EXPECT_NEAR(b.structure.floor_offset, -0.1 * n.dot(current.gravity_normal), 0.02);
  EXPECT_FALSE(b.structure.has_ceiling);
  EXPECT_EQ(b.structure.ceiling_offset, 0.0);
  // Outdoor mode: a few ceiling-labelled surfels (30 against 800 floor ones) make no ceiling.
  AtlantaStructure outdoor = current;
  outdoor.has_ceiling = false;
  outdoor.ceiling_offset = 0;
  const Room sky = MakeRoom(n, 0, 2.5, 800, 30, 6);
  const StructureRefit c = RefitStructure(sky.means, sky.opacities, sky.semantics, outdoor,
                                          Eigen::Vector3d(0, 0, 1.5), opt);
  ASSERT_TRUE(c.refitted);
  EXPECT_FALSE(c.structure.has_ceiling);
  EXPECT_EQ(c.structure.ceiling_offset, 0.0);
  ASSERT_FALSE(c.warnings.empty());
  EXPECT_NE(c.warnings.back().find("ignored"), std::string::npos) << c.warnings.back();
  // Indoors, a "ceiling" between the floor and the cameras is no ceiling.
  const Room room = MakeRoom(n, 0, 2.5, 800, 400, 5);
  const StructureRefit d = RefitStructure(room.means, room.opacities, room.semantics, current,
                                          Eigen::Vector3d(0, 0, 2.8), opt);
  ASSERT_TRUE(d.refitted);
  EXPECT_FALSE(d.structure.has_ceiling);
  const StructureRefit ok = RefitStructure(room.means, room.opacities, room.semantics, current,
                                           Eigen::Vector3d(0, 0, 1.5), opt);
  ASSERT_TRUE(ok.refitted);
  EXPECT_TRUE(ok.structure.has_ceiling);
  EXPECT_NEAR(ok.structure.ceiling_offset, 2.5, 0.02);
}

// A street whose road surfels are scattered over a 1 m slab, with 10 % of them on a plane 30 cm above
// the true road (the synth street's re-fit: 536 of 5387): the floor fit is not trusted and the
// current floor stays; with the guard off, the weak plane would replace it.
TEST(StructureRefit, KeepFloorRefitsOnlyTheCeiling) {
  // The current floor is 8 cm off the floor surfels (a measured floor the surfels of an early model
  // disagree with): with keep_floor it stays, normal included, and the ceiling is fitted from the
  // surfels although the structure had none.
  const Eigen::Vector3d n = Eigen::Vector3d(0.05, -0.1, 1).normalized();
  const Room room = MakeRoom(n, -0.4, 2.1, 1500, 800, 5);
  AtlantaStructure current;
  current.gravity_normal = Eigen::AngleAxisd(1.0 * M_PI / 180, n.unitOrthogonal()) * n;
  current.floor_offset = -0.32;
  current.has_ceiling = false;
  StructureRefitOptions opt;
  opt.ransac.iterations = 20;
  opt.keep_floor = true;
  for (bool full : {false, true}) {
    opt.update_full = full;
    const StructureRefit r = RefitStructure(room.means, room.opacities, room.semantics, current, 1.2 * n, opt);
    ASSERT_TRUE(r.refitted);
    EXPECT_TRUE(r.floor_kept);
    EXPECT_EQ(r.structure.gravity_normal, current.gravity_normal);
    EXPECT_EQ(r.structure.floor_offset, current.floor_offset);
    ASSERT_TRUE(r.structure.has_ceiling);
    EXPECT_NEAR(r.structure.ceiling_offset, 2.1, 0.05);  // n . x along a normal 1 deg off, over +-2 m
  }
}

TEST(StructureRefit, WeakFloorFitKeepsTheCurrentFloor) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-10, 10), slab(-0.5, 0.5);
  std::vector<float> m, o, s;
  for (int i = 0; i < 2000; ++i) {
    const double z = i < 200 ? 0.3 : slab(rng);
    m.insert(m.end(), {float(uni(rng)), float(uni(rng)), float(z)});
    o.push_back(0.9f);
    s.insert(s.end(), {0.1f, 0.7f, 0.1f, 0.1f});  // floor
  }
  const int64_t k = int64_t(o.size());
  const torch::Tensor means = torch::tensor(m).view({k, 3}), op = torch::tensor(o), sem = torch::tensor(s).view({k, 4});
  AtlantaStructure current;
  current.gravity_normal = Eigen::Vector3d::UnitZ();
  current.floor_offset = 0.0;
  current.has_ceiling = false;
  StructureRefitOptions opt;
  opt.ransac.iterations = 20;
  const StructureRefit r = RefitStructure(means, op, sem, current, Eigen::Vector3d(0, 0, 1.7), opt);
  EXPECT_TRUE(r.floor_kept);
  EXPECT_EQ(r.structure.floor_offset, 0.0);
  EXPECT_EQ(r.structure.gravity_normal, current.gravity_normal);
  EXPECT_LT(r.floor_inliers, 0.3 * 2000);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.front().find("keeping the current floor"), std::string::npos) << r.warnings.front();
  opt.min_floor_inlier_fraction = 0;
  const StructureRefit weak = RefitStructure(means, op, sem, current, Eigen::Vector3d(0, 0, 1.7), opt);
  EXPECT_FALSE(weak.floor_kept);
  EXPECT_NEAR(weak.structure.floor_offset, 0.3, 0.03);
}

}  // namespace
}  // namespace atlasgs
