#include "atlasgs/atlanta/structure_losses.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <functional>
#include <random>

#include "atlasgs/scene/dataset.h"
#include "atlasgs/util/gradient_check.h"

namespace atlasgs {
namespace {

const auto kD = torch::TensorOptions().dtype(torch::kFloat64);

struct Surfels {
  torch::Tensor means, quats, semantics, select, structure;
};

Surfels RandomSurfels(int n, uint64_t seed) {
  torch::manual_seed(seed);
  Surfels s;
  s.means = torch::randn({n, 3}, kD);
  s.quats = torch::randn({n, 4}, kD);
  s.semantics = torch::softmax(2 * torch::randn({n, 4}, kD), 1);
  s.select = torch::rand({n}, kD) > 0.2;
  s.structure = torch::tensor({0.1, 0.2, 0.9, -0.7, 1.6}, kD);
  return s;
}

Eigen::Vector3d Normal(const Eigen::Vector4d& q) {
  const Eigen::Quaterniond u(q[0], q[1], q[2], q[3]);
  return u.normalized().toRotationMatrix().col(2);
}

TEST(StructureLosses, SurfelNormalIsThirdRotationColumn) {
  const Surfels s = RandomSurfels(20, 1);
  const torch::Tensor n = SurfelNormals(s.quats);
  auto q = s.quats.accessor<double, 2>();
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d e = Normal(Eigen::Vector4d(q[i][0], q[i][1], q[i][2], q[i][3]));
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(n[i][a].item<double>(), e[a], 1e-12);
  }
}

// Direct loop over the surfels of §4.3 (with the robust plane term and wall weights when asked).
Structure3dTerms Loop3d(const Surfels& s, bool use_ceiling, const Structure3dOptions& o = {}) {
  auto m = s.means.accessor<double, 2>(), q = s.quats.accessor<double, 2>(), p = s.semantics.accessor<double, 2>();
  auto sel = s.select.accessor<bool, 1>();
  auto st = s.structure.accessor<double, 1>();
  const Eigen::Vector3d ng = Eigen::Vector3d(st[0], st[1], st[2]).normalized();
  double sum[3][2] = {{0, 0}, {0, 0}, {0, 0}};  // [class][normal, plane]
  int64_t cnt[3] = {0, 0, 0};
  for (int64_t i = 0; i < s.means.size(0); ++i) {
    if (!sel[i]) continue;
    int label = 0;
    for (int c = 1; c < 4; ++c)
      if (p[i][c] > p[i][label]) label = c;
    if (label == kOther) continue;
    const Eigen::Vector3d n = Normal(Eigen::Vector4d(q[i][0], q[i][1], q[i][2], q[i][3]));
    const Eigen::Vector3d x(m[i][0], m[i][1], m[i][2]);
    ++cnt[label];
    if (label == kWall) {
      sum[0][0] += std::abs(n.dot(ng)) * (o.weight_walls ? p[i][kWall] : 1.0);
    } else {
      const double d = label == kFloor ? st[3] : st[4];
      const double dist = std::abs(x.dot(ng) - d), sc = o.plane_scale;
      sum[label][0] += (1 - std::abs(n.dot(ng))) * p[i][label] * (sc > 0 ? 1 / (1 + dist / sc) : 1.0);
      sum[label][1] += (sc > 0 ? sc * std::log(1 + dist / sc) : dist) * p[i][label];
    }
  }
  Structure3dTerms t;
  auto mean = [&](int c, int k) { return cnt[c] ? sum[c][k] / cnt[c] : 0.0; };
  t.wall = torch::tensor(mean(0, 0), kD);
  t.floor = torch::tensor(mean(1, 0) + mean(1, 1), kD);
  t.ceiling = torch::tensor(use_ceiling ? mean(2, 0) + mean(2, 1) : 0.0, kD);
  t.num_wall = cnt[0];
  t.num_floor = cnt[1];
  t.num_ceiling = use_ceiling ? cnt[2] : 0;
  return t;
}

TEST(StructureLosses, Structure3dMatchesDirectLoop) {
  const Surfels s = RandomSurfels(200, 2);
  for (bool use_ceiling : {true, false}) {
    const Structure3dTerms got = Structure3dLoss(s.means, s.quats, s.semantics, s.select, s.structure, use_ceiling);
    const Structure3dTerms want = Loop3d(s, use_ceiling);
    EXPECT_GT(want.num_floor, 10);
    EXPECT_GT(want.num_wall, 10);
    EXPECT_EQ(got.num_floor, want.num_floor);
    EXPECT_EQ(got.num_wall, want.num_wall);
    EXPECT_EQ(got.num_ceiling, want.num_ceiling);
    EXPECT_NEAR(got.floor.item<double>(), want.floor.item<double>(), 1e-12);
    EXPECT_NEAR(got.wall.item<double>(), want.wall.item<double>(), 1e-12);
    EXPECT_NEAR(got.ceiling.item<double>(), want.ceiling.item<double>(), 1e-12);
    if (use_ceiling) EXPECT_GT(got.ceiling.item<double>(), 0);
    else EXPECT_EQ(got.ceiling.item<double>(), 0.0);
  }
}

TEST(StructureLosses, Structure3dRobustPlaneAndWallWeightsMatchDirectLoop) {
  const Surfels s = RandomSurfels(200, 7);
  Structure3dOptions o;
  o.plane_scale = 0.05;
  o.weight_walls = true;
  const Structure3dTerms got = Structure3dLoss(s.means, s.quats, s.semantics, s.select, s.structure, true, o);
  const Structure3dTerms want = Loop3d(s, true, o);
  EXPECT_NEAR(got.floor.item<double>(), want.floor.item<double>(), 1e-12);
  EXPECT_NEAR(got.ceiling.item<double>(), want.ceiling.item<double>(), 1e-12);
  EXPECT_NEAR(got.wall.item<double>(), want.wall.item<double>(), 1e-12);
  EXPECT_LT(got.floor.item<double>(), Loop3d(s, true).floor.item<double>());  // the estimator is below |d|
  // The orientation weight carries no gradient (an IRLS weight), so finite differences agree with the
  // gradient only where it is constant: in the rotations and the probabilities. The pull on positions
  // and planes is checked against its closed form below.
  auto loss = [&](const torch::Tensor& quats, const torch::Tensor& sem) {
    return Structure3dLoss(s.means, quats, sem, s.select, s.structure, true, o).Total();
  };
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(x, s.semantics); }, s.quats), 1e-6);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(s.quats, x); }, s.semantics), 1e-6);
}

TEST(StructureLosses, Structure3dRobustPlaneBarelyPullsAFarFloorSurfel) {
  // Two horizontal floor-labelled surfels, one 1 cm above the floor plane and one 1 m above it (a
  // table top labelled floor): with plane_scale 5 cm the far one's pull is 1/(1 + 20) of the near
  // one's, against an equal pull with the reference's |d|.
  const auto kOpt = torch::TensorOptions().dtype(torch::kFloat64);
  const torch::Tensor st = torch::tensor({0.0, 0.0, 1.0, 0.0, 2.5}, kOpt);
  const torch::Tensor quats = torch::tensor({1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0}, kOpt).view({2, 4});
  const torch::Tensor sem = torch::tensor({0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0}, kOpt).view({2, 4});
  auto pull = [&](const Structure3dOptions& o) {
    const torch::Tensor means = torch::tensor({0.0, 0.0, 0.01, 1.0, 0.0, 1.0}, kOpt).view({2, 3}).requires_grad_(true);
    Structure3dLoss(means, quats, sem, torch::Tensor(), st, true, o).Total().backward();
    return std::make_pair(means.grad()[0][2].item<double>(), means.grad()[1][2].item<double>());
  };
  const auto [near_l1, far_l1] = pull({});
  EXPECT_NEAR(far_l1, near_l1, 1e-12);
  Structure3dOptions robust;
  robust.plane_scale = 0.05;
  const auto [near_r, far_r] = pull(robust);
  EXPECT_NEAR(near_r, near_l1 / (1 + 0.01 / 0.05), 1e-12);
  EXPECT_NEAR(far_r, near_l1 / (1 + 1.0 / 0.05), 1e-12);
}

TEST(StructureLosses, Structure3dEmptySetsAreZeroWithoutCrash) {
  Surfels s = RandomSurfels(30, 3);
  // Every surfel "other": nothing to constrain.
  s.semantics = torch::zeros({30, 4}, kD);
  s.semantics.select(1, kOther).fill_(1);
  Structure3dTerms t = Structure3dLoss(s.means, s.quats, s.semantics, s.select, s.structure, true);
  EXPECT_EQ(t.Total().item<double>(), 0.0);
  EXPECT_EQ(t.num_floor + t.num_ceiling + t.num_wall, 0);
  // No surfel at all.
  t = Structure3dLoss(torch::zeros({0, 3}, kD), torch::zeros({0, 4}, kD), torch::zeros({0, 4}, kD), torch::Tensor(),
                      s.structure, true);
  EXPECT_EQ(t.Total().item<double>(), 0.0);
}

TEST(StructureLosses, Structure3dIsZeroOnAPerfectAtlantaRoom) {
  // Floor at n.x = -0.7, ceiling at 1.6, walls vertical, all labelled with probability 1.
  const Eigen::Vector3d ng = Eigen::Vector3d(0.1, 0.2, 0.9).normalized();
  const Eigen::Quaterniond up = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ng);
  const Eigen::Vector3d h = ng.unitOrthogonal();
  const Eigen::Quaterniond side = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), h);
  std::vector<double> means, quats, sem;
  for (int i = 0; i < 12; ++i) {
    const int cls = i % 3;  // wall, floor, ceiling
    const Eigen::Vector3d t = Eigen::Vector3d(0.3 * i, -0.2 * i, 0.05 * i);
    const Eigen::Vector3d x = cls == 0 ? t : t - t.dot(ng) * ng + (cls == 1 ? -0.7 : 1.6) * ng;
    const Eigen::Quaterniond q = cls == 0 ? side : up;
    means.insert(means.end(), {x.x(), x.y(), x.z()});
    quats.insert(quats.end(), {q.w(), q.x(), q.y(), q.z()});
    for (int c = 0; c < 4; ++c) sem.push_back(c == cls ? 1.0 : 0.0);
  }
  const Structure3dTerms t =
      Structure3dLoss(torch::tensor(means, kD).view({12, 3}), torch::tensor(quats, kD).view({12, 4}),
                      torch::tensor(sem, kD).view({12, 4}), torch::Tensor(),
                      torch::tensor({0.1, 0.2, 0.9, -0.7, 1.6}, kD), true);
  EXPECT_EQ(t.num_wall, 4);
  EXPECT_NEAR(t.Total().item<double>(), 0.0, 1e-12);
}

TEST(StructureLosses, Structure3dGradientsMatchFiniteDifferences) {
  const Surfels s = RandomSurfels(60, 4);
  auto loss = [&](const torch::Tensor& means, const torch::Tensor& quats, const torch::Tensor& sem,
                  const torch::Tensor& st) { return Structure3dLoss(means, quats, sem, s.select, st, true).Total(); };
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(s.means, s.quats, s.semantics, x); }, s.structure),
            1e-6);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(x, s.quats, s.semantics, s.structure); }, s.means),
            1e-6);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(s.means, x, s.semantics, s.structure); }, s.quats),
            1e-6);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(s.means, s.quats, x, s.structure); }, s.semantics),
            1e-6);
}

// §4.4 by a loop over pixels.
double Loop2d(const torch::Tensor& nr, const torch::Tensor& ns, const torch::Tensor& sem, const Eigen::Vector3d& g,
              double lw, double lh) {
  const int64_t h = nr.size(0), w = nr.size(1);
  auto a = nr.accessor<double, 3>(), b = ns.accessor<double, 3>(), s = sem.accessor<double, 3>();
  double wr = 0, ws = 0, hr = 0, hs = 0;
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) {
      const double er = std::abs(a[y][x][0] * g[0] + a[y][x][1] * g[1] + a[y][x][2] * g[2]);
      const double es = std::abs(b[y][x][0] * g[0] + b[y][x][1] * g[1] + b[y][x][2] * g[2]);
      const double ww = s[y][x][0], wh = s[y][x][1] + s[y][x][2];
      wr += er * ww;
      hr += (1 - er) * wh;
      if (y > 0 && y < h - 1 && x > 0 && x < w - 1) ws += es * ww, hs += (1 - es) * wh;
    }
  const double n = h * w, ni = (h - 2) * (w - 2);
  return lw * (wr / n + ws / ni) + lh * (hr / n + hs / ni);
}

struct Maps {
  torch::Tensor normal, surface, semantics, structure;
  Eigen::Matrix3d rotation;
};

Maps RandomMaps(uint64_t seed) {
  torch::manual_seed(seed);
  Maps m;
  const int h = 7, w = 6;
  m.normal = torch::nn::functional::normalize(torch::randn({h, w, 3}, kD),
                                              torch::nn::functional::NormalizeFuncOptions().dim(2));
  m.surface = torch::nn::functional::normalize(torch::randn({h, w, 3}, kD),
                                               torch::nn::functional::NormalizeFuncOptions().dim(2));
  m.surface.slice(0, 0, 1).zero_();  // border of a depth-derived map
  m.semantics = torch::softmax(torch::randn({h, w, 4}, kD), 2);
  m.structure = torch::tensor({0.3, -0.2, 1.1, 0.4, 2.0}, kD);
  m.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  return m;
}

TEST(StructureLosses, Structure2dMatchesDirectLoopInCameraFrame) {
  const Maps m = RandomMaps(5);
  const torch::Tensor g = GravityInCamera(m.structure, m.rotation);
  const Eigen::Vector3d want_g = m.rotation * Eigen::Vector3d(0.3, -0.2, 1.1).normalized();
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(g[a].item<double>(), want_g[a], 1e-12);
  for (auto [lw, lh] : {std::pair{1.0, 1.0}, std::pair{0.5, 2.0}})
    EXPECT_NEAR(Structure2dLoss(m.normal, m.surface, m.semantics, g, lw, lh).item<double>(),
                Loop2d(m.normal, m.surface, m.semantics, want_g, lw, lh), 1e-12);
}

TEST(StructureLosses, Structure2dGradientsMatchFiniteDifferences) {
  const Maps m = RandomMaps(6);
  auto loss = [&](const torch::Tensor& n, const torch::Tensor& s, const torch::Tensor& sem, const torch::Tensor& st) {
    return Structure2dLoss(n, s, sem, GravityInCamera(st, m.rotation));
  };
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(m.normal, m.surface, m.semantics, x); }, m.structure),
            1e-6);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(x, m.surface, m.semantics, m.structure); }, m.normal),
            1e-6);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(m.normal, x, m.semantics, m.structure); }, m.surface),
            1e-6);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return loss(m.normal, m.surface, x, m.structure); }, m.semantics),
            1e-6);
}

TEST(StructureLosses, WallDirectionsRecoverAnAtlantaLayout) {
  // Gravity tilted; walls at 20 and 110 deg (a Manhattan pair) and a weaker 65 deg wall, 3 deg noise.
  const Eigen::Vector3d up = Eigen::Vector3d(0.1, -0.2, 1).normalized();
  Eigen::Vector3d u = Eigen::Vector3d::UnitX();
  u = (u - u.dot(up) * up).normalized();
  const Eigen::Vector3d v = up.cross(u);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 3 * M_PI / 180);
  std::vector<double> rows;
  const double angles[3] = {20, 110, 65};
  const int counts[3] = {400, 300, 120};
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < counts[k]; ++i) {
      const double a = angles[k] * M_PI / 180 + noise(rng);
      const double sign = i % 2 ? -1 : 1;  // a wall's normal may face either way
      const Eigen::Vector3d n = sign * (std::cos(a) * u + std::sin(a) * v) + 0.05 * noise(rng) * up;
      rows.insert(rows.end(), {n.x(), n.y(), n.z()});
    }
  // Mislabelled floor normals must be ignored.
  for (int i = 0; i < 200; ++i) rows.insert(rows.end(), {up.x(), up.y(), up.z()});
  const int64_t m = static_cast<int64_t>(rows.size() / 3);
  const torch::Tensor normals = torch::tensor(rows, kD).view({m, 3});
  const std::vector<Eigen::Vector3d> dirs = ClusterWallDirections(normals, torch::Tensor(), up);
  ASSERT_EQ(dirs.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(dirs[k].norm(), 1.0, 1e-9);
    EXPECT_NEAR(dirs[k].dot(up), 0.0, 1e-9);
    const Eigen::Vector3d want = std::cos(angles[k] * M_PI / 180) * u + std::sin(angles[k] * M_PI / 180) * v;
    EXPECT_LT(std::acos(std::min(1.0, std::abs(dirs[k].dot(want)))) * 180 / M_PI, 1.0) << "direction " << k;
  }
  // The loss is the direct formula over assigned normals, 0 on perfectly aligned ones.
  std::vector<double> d;
  for (const auto& e : dirs) d.insert(d.end(), {e.x(), e.y(), e.z()});
  const torch::Tensor dt = torch::tensor(d, kD).view({3, 3});
  const torch::Tensor unit = torch::nn::functional::normalize(normals, torch::nn::functional::NormalizeFuncOptions().dim(1));
  double sum = 0;
  int cnt = 0;
  for (int64_t i = 0; i < m; ++i) {
    double best = 0;
    for (int k = 0; k < 3; ++k) best = std::max(best, std::abs((unit[i] * dt[k]).sum().item<double>()));
    if (best >= std::cos(30 * M_PI / 180)) sum += 1 - best, ++cnt;
  }
  EXPECT_EQ(cnt, m - 200);
  EXPECT_NEAR(WallDirectionLoss(unit, dt).item<double>(), sum / cnt, 1e-12);
  EXPECT_NEAR(WallDirectionLoss(dt, dt).item<double>(), 0.0, 1e-12);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return WallDirectionLoss(x, dt); }, unit.slice(0, 0, 50)), 1e-6);
  // No usable normal: no direction, no crash.
  EXPECT_TRUE(ClusterWallDirections(normals.slice(0, m - 200), torch::Tensor(), up).empty());
  EXPECT_EQ(WallDirectionLoss(unit, torch::zeros({0, 3}, kD)).item<double>(), 0.0);
}

}  // namespace
}  // namespace atlasgs
