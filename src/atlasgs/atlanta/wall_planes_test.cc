#include "atlasgs/atlanta/wall_planes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "atlasgs/atlanta/structure_losses.h"  // SurfelNormals
#include "atlasgs/util/error.h"
#include "atlasgs/util/gradient_check.h"

namespace atlasgs {
namespace {

const auto kD = torch::TensorOptions().dtype(torch::kFloat64);
constexpr double kDeg = M_PI / 180;

struct Wall {
  Eigen::Vector3d normal;  // horizontal, unit
  double offset;
};

Eigen::Vector3d Horizontal(double deg) { return {std::cos(deg * kDeg), std::sin(deg * kDeg), 0}; }

// A non-Manhattan six-walled room (gravity +z): wall directions 0, 90, 0, 30, 90, 138 deg (mod 180),
// as a convex hexagon with corners of 90, 90, 150, 120, 132 and 138 deg has them.
std::vector<Wall> HexagonWalls() {
  return {{Horizontal(0), 2.0},   {Horizontal(90), 1.5},  {Horizontal(180), 2.2},
          {Horizontal(30), 1.9},  {Horizontal(270), 1.8}, {Horizontal(138), 2.1}};
}

struct Cloud {
  torch::Tensor means, normals, weights;
};

// Surfels on each wall: offset noise sigma_m, normals tilted by up to tilt_deg, `per_wall` each,
// plus `clutter` surfels anywhere with random normals (furniture labelled wall).
Cloud WallSurfels(const std::vector<Wall>& walls, int per_wall, double sigma_m, double tilt_deg, int clutter,
                  uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> uni(-1, 1);
  std::vector<double> m, n, w;
  for (const Wall& wall : walls) {
    const Eigen::Vector3d along = Eigen::Vector3d::UnitZ().cross(wall.normal);
    for (int i = 0; i < per_wall; ++i) {
      const Eigen::Vector3d p = wall.offset * wall.normal + 1.5 * uni(rng) * along +
                                Eigen::Vector3d(0, 0, 1.4 + 1.4 * uni(rng)) + sigma_m * gauss(rng) * wall.normal;
      Eigen::Vector3d q = wall.normal + std::tan(tilt_deg * kDeg) * uni(rng) * along +
                          std::tan(tilt_deg * kDeg) * uni(rng) * Eigen::Vector3d::UnitZ();
      q.normalize();
      m.insert(m.end(), {p.x(), p.y(), p.z()});
      n.insert(n.end(), {q.x(), q.y(), q.z()});
      w.push_back(0.5 + 0.5 * std::abs(uni(rng)));
    }
  }
  for (int i = 0; i < clutter; ++i) {
    Eigen::Vector3d q(gauss(rng), gauss(rng), gauss(rng));
    q.normalize();
    m.insert(m.end(), {2 * uni(rng), 2 * uni(rng), 1.4 + 1.4 * uni(rng)});
    n.insert(n.end(), {q.x(), q.y(), q.z()});
    w.push_back(1.0);
  }
  const int64_t rows = static_cast<int64_t>(w.size());
  return {torch::tensor(m, kD).view({rows, 3}), torch::tensor(n, kD).view({rows, 3}), torch::tensor(w, kD)};
}

const WallPlane* Find(const std::vector<WallPlane>& planes, const Wall& wall, double max_deg) {
  for (const WallPlane& p : planes) {
    const double c = p.normal.dot(wall.normal);
    if (std::abs(c) < std::cos(max_deg * kDeg)) continue;
    if (std::abs((c > 0 ? p.offset : -p.offset) - wall.offset) < 0.1) return &p;
  }
  return nullptr;
}

TEST(WallPlanes, RecoversTheSixWallsOfANonManhattanRoom) {
  const std::vector<Wall> walls = HexagonWalls();
  const Cloud c = WallSurfels(walls, 800, 0.02, 8, 600, 3);
  const std::vector<WallPlane> planes = ClusterWallPlanes(c.means, c.normals, c.weights, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(planes.size(), walls.size());
  for (const Wall& wall : walls) {
    const WallPlane* p = Find(planes, wall, 1.0);
    ASSERT_NE(p, nullptr) << "wall at " << wall.offset << " with normal " << wall.normal.transpose();
    const double offset = p->normal.dot(wall.normal) > 0 ? p->offset : -p->offset;
    EXPECT_NEAR(offset, wall.offset, 0.005);
    // 3 x 1.4826 x MAD of a 2 cm Gaussian is ~6 cm (the normal tilt moves no position).
    EXPECT_GT(p->tolerance, 0.04);
    EXPECT_LT(p->tolerance, 0.08);
    EXPECT_GT(p->support, 0.1);
    EXPECT_NEAR(p->normal.z(), 0, 1e-9);
  }
  // The same rows give the same planes (a resumed run re-clusters to the same values).
  const std::vector<WallPlane> again = ClusterWallPlanes(c.means, c.normals, c.weights, Eigen::Vector3d::UnitZ());
  ASSERT_EQ(again.size(), planes.size());
  for (size_t i = 0; i < planes.size(); ++i) EXPECT_EQ(again[i].offset, planes[i].offset);
}

TEST(WallPlanes, ToleranceFollowsTheScatterAndWeakPlanesAreDropped) {
  // Two parallel walls 3 m apart, one sharp (5 mm) and one noisy (3 cm), and a third 40 surfels
  // strong (under 2 % of the weight).
  std::vector<Wall> walls = {{Horizontal(0), 1.0}, {Horizontal(0), -2.0}};
  const Cloud sharp = WallSurfels({walls[0]}, 1500, 0.005, 5, 0, 5);
  const Cloud noisy = WallSurfels({walls[1]}, 1500, 0.03, 5, 0, 6);
  const Cloud weak = WallSurfels({{Horizontal(0), 0.3}}, 40, 0.005, 5, 0, 7);
  const torch::Tensor means = torch::cat({sharp.means, noisy.means, weak.means});
  const torch::Tensor normals = torch::cat({sharp.normals, noisy.normals, weak.normals});
  const std::vector<WallPlane> planes = ClusterWallPlanes(means, normals, {}, Eigen::Vector3d::UnitZ());
  ASSERT_EQ(planes.size(), 2u);
  const WallPlane* a = Find(planes, walls[0], 1);
  const WallPlane* b = Find(planes, walls[1], 1);
  ASSERT_TRUE(a && b);
  EXPECT_LT(a->tolerance, 0.025);
  EXPECT_GT(b->tolerance, 0.06);
  EXPECT_LE(b->tolerance, WallPlaneOptions{}.max_distance_m);
}

TEST(WallPlanes, NoUsableRowsGiveNoPlanes) {
  const Cloud c = WallSurfels(HexagonWalls(), 50, 0.01, 5, 0, 1);
  // Seen with x as the vertical, every normal is vertical or at most 60 deg from it: nothing is a wall.
  const torch::Tensor up_normals = c.normals * torch::tensor({1.0, 0.5, 0.5}, kD) + torch::tensor({2.0, 0.0, 0.0}, kD);
  EXPECT_TRUE(ClusterWallPlanes(c.means, up_normals, c.weights, Eigen::Vector3d::UnitX()).empty());
  EXPECT_TRUE(ClusterWallPlanes(torch::zeros({0, 3}, kD), torch::zeros({0, 3}, kD), {}, Eigen::Vector3d::UnitZ()).empty());
  WallPlaneOptions bad;
  bad.max_distance_m = 0.001;
  EXPECT_THROW(ClusterWallPlanes(c.means, c.normals, c.weights, Eigen::Vector3d::UnitZ(), bad), Error);
}

torch::Tensor TwoPlanes() {
  return WallPlaneTensor({{Horizontal(0), 1.0, 0.05, 0.5}, {Horizontal(90), -0.5, 0.1, 0.5}}, torch::kFloat64);
}

TEST(WallPlanes, Loss3dIsTheFloorTermOnAssignedSurfelsOnly) {
  const torch::Tensor planes = TwoPlanes();
  // Rows: on plane 0 but 2 cm off and 10 deg tilted; on plane 1, 5 cm off; 20 cm off plane 0 (beyond
  // its tolerance); on plane 0 with a normal 45 deg away (not assigned).
  const Eigen::Vector3d tilted = std::cos(10 * kDeg) * Horizontal(0) + std::sin(10 * kDeg) * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d far_normal = Horizontal(45);
  const torch::Tensor means = torch::tensor({1.02, 0.3, 1.0, 0.4, -0.55, 2.0, 1.2, 0.0, 1.0, 1.0, 0.5, 0.5}, kD).view({4, 3});
  const torch::Tensor normals = torch::tensor({tilted.x(), tilted.y(), tilted.z(), 0.0, -1.0, 0.0, 1.0, 0.0, 0.0,
                                               far_normal.x(), far_normal.y(), far_normal.z()}, kD).view({4, 3});
  const double expected = ((1 - std::cos(10 * kDeg)) + 0) / 2 + (0.02 + 0.05) / 2;
  EXPECT_NEAR(WallPlaneLoss3d(means, normals, planes).item<double>(), expected, 1e-12);
  // Only the assigned rows carry a gradient.
  const torch::Tensor x = means.clone().requires_grad_(true);
  WallPlaneLoss3d(x, normals, planes).backward();
  EXPECT_GT(x.grad()[0].abs().sum().item<double>(), 0);
  EXPECT_GT(x.grad()[1].abs().sum().item<double>(), 0);
  EXPECT_EQ(x.grad()[2].abs().sum().item<double>(), 0);
  EXPECT_EQ(x.grad()[3].abs().sum().item<double>(), 0);
  EXPECT_EQ(WallPlaneLoss3d(means, normals, torch::zeros({0, 5}, kD)).item<double>(), 0);
}

TEST(WallPlanes, Loss3dGradientMatchesFiniteDifferences) {
  const torch::Tensor planes = TwoPlanes();
  torch::manual_seed(2);
  const torch::Tensor means = torch::tensor({1.03, 0.1, 1.0, -0.2, -0.47, 1.5}, kD).view({2, 3});
  const torch::Tensor quats = torch::tensor({0.5, 0.45, 0.55, 0.5, 0.7, 0.72, 0.0, 0.05}, kD).view({2, 4});
  ASSERT_GT(WallPlaneLoss3d(means, SurfelNormals(quats), planes).item<double>(), 0);
  EXPECT_LT(GradientError([&](const torch::Tensor& m) { return WallPlaneLoss3d(m, SurfelNormals(quats), planes); }, means),
            1e-6);
  EXPECT_LT(GradientError([&](const torch::Tensor& q) { return WallPlaneLoss3d(means, SurfelNormals(q), planes); }, quats),
            1e-6);
}

TEST(WallPlanes, Loss2dMeasuresTheRelativeDistanceOfTheDepthPointsInTheCameraFrame) {
  // A camera 2 m in front of the wall x = 1 (normal +x), looking along +x (camera z = world x).
  Eigen::Matrix3d r;
  r << 0, 1, 0, 0, 0, 1, 1, 0, 0;  // rows: camera x = world y, camera y = world z, camera z = world x
  const Eigen::Vector3d centre(-1, 0, 1.2);
  const Eigen::Vector3d t = -r * centre;
  const torch::Tensor planes = WallPlanesInCamera(TwoPlanes(), r, t);
  // The wall is at camera depth 2: n_c = (0, 0, 1), o_c = 2.
  EXPECT_NEAR(planes[0][2].item<double>(), 1, 1e-12);
  EXPECT_NEAR(planes[0][3].item<double>(), 2, 1e-12);
  const int h = 6, w = 8;
  const torch::Tensor xs = torch::linspace(-0.5, 0.5, w, kD).view({1, w}).expand({h, w});
  const torch::Tensor ys = torch::linspace(-0.3, 0.3, h, kD).view({h, 1}).expand({h, w});
  torch::Tensor depth = torch::full({h, w}, 2.0, kD);
  auto points = [&](const torch::Tensor& z) { return torch::stack({z * xs, z * ys, z}, -1); };
  const torch::Tensor normal = torch::zeros({h, w, 3}, kD).index_put_({"...", 2}, -1.0);  // facing the camera
  const torch::Tensor wall = torch::ones({h, w}, torch::kBool);
  EXPECT_NEAR(WallPlaneLoss2d(points(depth), normal, wall, planes).item<double>(), 0, 1e-12);
  // 3 cm bulge on the left half: assigned (within 5 cm), relative error 0.03 / 2.03 there.
  depth.slice(1, 0, w / 2) += 0.03;
  EXPECT_NEAR(WallPlaneLoss2d(points(depth), normal, wall, planes).item<double>(), 0.5 * 0.03 / 2.03, 1e-12);
  // 10 cm: beyond the tolerance, left alone, unless the depth targets are that uncertain (6 % of
  // 2.1 m); and pixels outside the mask do not count.
  depth.slice(1, 0, w / 2) += 0.07;
  EXPECT_NEAR(WallPlaneLoss2d(points(depth), normal, wall, planes).item<double>(), 0, 1e-12);
  EXPECT_NEAR(WallPlaneLoss2d(points(depth), normal, wall, planes, 30, 0.06).item<double>(), 0.5 * 0.1 / 2.1, 1e-12);
  EXPECT_NEAR(WallPlaneLoss2d(points(depth), normal, wall, planes, 30, 0.04).item<double>(), 0, 1e-12);
  depth.fill_(2.01);
  torch::Tensor half = wall.clone();
  half.slice(0, 0, h / 2) = false;
  EXPECT_NEAR(WallPlaneLoss2d(points(depth), normal, half, planes).item<double>(), 0.01 / 2.01, 1e-12);
  EXPECT_LT(GradientError([&](const torch::Tensor& z) { return WallPlaneLoss2d(points(z), normal, wall, planes); },
                          depth),
            1e-6);
}

// A floor seen in a rendered surface: 2,000 rows on the plane g . x = -1.2 (1 cm noise, normals up to
// 10 deg off +-g), 1,200 on table tops 0.75 m higher with upward normals, 1,500 on walls with
// horizontal normals, under a tilted gravity. The wall rows do not qualify, and the median, re-taken
// near itself, skips the table tops: the floor comes back within 2 mm (a plain median of the
// mixture lies 8 mm high, at the floor's 80th percentile). With the table tops outweighing the floor they win: the
// weights are used.
TEST(WallPlanes, HorizontalPlaneOffsetIsTheWeightedMedianOfTheHorizontalRows) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> uni(-1, 1);
  const Eigen::Vector3d g = Eigen::Vector3d(0.1, -0.2, 1).normalized();
  const Eigen::Vector3d a = g.cross(Eigen::Vector3d::UnitX()).normalized(), b = g.cross(a);
  std::vector<double> m, n, w;
  auto add = [&](double offset, double sigma, const Eigen::Vector3d& normal, double weight) {
    const Eigen::Vector3d p = offset * g + 3 * uni(rng) * a + 3 * uni(rng) * b + sigma * gauss(rng) * g;
    m.insert(m.end(), {p.x(), p.y(), p.z()});
    n.insert(n.end(), {normal.x(), normal.y(), normal.z()});
    w.push_back(weight);
  };
  const double tilt = std::tan(10 * kDeg);
  for (int i = 0; i < 2000; ++i) add(-1.2, 0.01, (g * (i % 2 ? 1 : -1) + tilt * uni(rng) * a).normalized(), 1.0);
  for (int i = 0; i < 1200; ++i) add(-0.45, 0.002, g, 1.0);
  for (int i = 0; i < 1500; ++i) add(0.3 * uni(rng), 0.5, (a + 0.2 * uni(rng) * g).normalized(), 1.0);
  auto tensor = [](const std::vector<double>& v, int64_t cols) {
    return torch::tensor(v, kD).view({static_cast<int64_t>(v.size()) / cols, cols});
  };
  const torch::Tensor means = tensor(m, 3), normals = tensor(n, 3);
  torch::Tensor weights = torch::tensor(w, kD);
  const std::optional<double> floor = HorizontalPlaneOffset(means, normals, weights, g);
  ASSERT_TRUE(floor.has_value());
  EXPECT_NEAR(*floor, -1.2, 0.002);
  EXPECT_NEAR(*HorizontalPlaneOffset(means, normals, weights, -g), 1.2, 0.002);  // the sign follows the gravity
  weights.slice(0, 2000, 3200) *= 3;                                          // table tops: 3,600 against 2,000
  EXPECT_NEAR(*HorizontalPlaneOffset(means, normals, weights, g), -0.45, 0.002);
  // Too few qualifying rows, or none: no offset.
  EXPECT_FALSE(HorizontalPlaneOffset(means.slice(0, 0, 50), normals.slice(0, 0, 50), {}, g).has_value());
  EXPECT_FALSE(HorizontalPlaneOffset(means.slice(0, 3200), normals.slice(0, 3200), {}, g).has_value());
  EXPECT_FALSE(HorizontalPlaneOffset(torch::zeros({0, 3}, kD), torch::zeros({0, 3}, kD), {}, g).has_value());
}

}  // namespace
}  // namespace atlasgs
