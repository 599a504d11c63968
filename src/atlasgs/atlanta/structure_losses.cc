#include "atlasgs/atlanta/structure_losses.h"

#include <algorithm>
#include <cmath>

#include "atlasgs/scene/dataset.h"  // SemanticClass
#include "atlasgs/util/error.h"

namespace atlasgs {

torch::Tensor GravityNormal(const torch::Tensor& structure) {
  ATLASGS_CHECK(structure.dim() == 1 && structure.size(0) == 5, "structure must be a 5-vector");
  const torch::Tensor n = structure.slice(0, 0, 3);
  return n / n.norm();
}

torch::Tensor SurfelNormals(const torch::Tensor& quats) {
  const torch::Tensor q = quats / quats.norm(2, 1, true);
  const torch::Tensor w = q.select(1, 0), x = q.select(1, 1), y = q.select(1, 2), z = q.select(1, 3);
  return torch::stack({2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)}, 1);
}

torch::Tensor MatrixTensor(const Eigen::Matrix3d& m, torch::Dtype dtype) {
  // Row-major copy: t[i][j] = m(i, j).
  const double rows[9] = {m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)};
  // clone: autograd may keep the tensor for the backward, it must not point at this stack array.
  return torch::from_blob(const_cast<double*>(rows), {3, 3}, torch::kFloat64).to(dtype).clone();
}

torch::Tensor GravityInCamera(const torch::Tensor& structure, const Eigen::Matrix3d& r) {
  return torch::matmul(MatrixTensor(r, structure.scalar_type()), GravityNormal(structure));
}

Structure3dTerms Structure3dLoss(const torch::Tensor& means, const torch::Tensor& quats, const torch::Tensor& semantics,
                                 const torch::Tensor& select, const torch::Tensor& structure, bool use_ceiling,
                                 const Structure3dOptions& options) {
  const int64_t n = means.size(0);
  ATLASGS_CHECK(quats.size(0) == n && semantics.size(0) == n && semantics.size(1) == kNumSemanticClasses,
                "Structure3dLoss: means, quats and semantics must have the same number of rows");
  Structure3dTerms t;
  const torch::Tensor zero = torch::zeros({}, means.options());
  t.floor = t.ceiling = t.wall = zero;
  if (n == 0) return t;
  torch::Tensor label;
  {
    torch::NoGradGuard g;
    label = semantics.argmax(1);
    if (select.defined()) label = torch::where(select, label, torch::full_like(label, -1));
  }
  const torch::Tensor ng = GravityNormal(structure);
  const torch::Tensor d_f = structure[3], d_c = structure[4];
  auto planar = [&](int cls, const torch::Tensor& d, torch::Tensor* out, int64_t* count) {
    const torch::Tensor idx = (label == cls).nonzero().squeeze(1);
    *count = idx.size(0);
    if (*count == 0) return;
    const torch::Tensor p = semantics.index_select(0, idx).select(1, cls);
    const torch::Tensor cosine = torch::matmul(SurfelNormals(quats.index_select(0, idx)), ng);
    const torch::Tensor dist = (torch::matmul(means.index_select(0, idx), ng) - d).abs();
    if (options.plane_scale > 0) {
      const double sc = options.plane_scale;
      const torch::Tensor weight = 1 / (1 + dist.detach() / sc);
      *out = ((1 - cosine.abs()) * p * weight).mean() + (sc * torch::log1p(dist / sc) * p).mean();
    } else {
      *out = ((1 - cosine.abs()) * p).mean() + (dist * p).mean();
    }
  };
  planar(kFloor, d_f, &t.floor, &t.num_floor);
  if (use_ceiling) planar(kCeiling, d_c, &t.ceiling, &t.num_ceiling);
  const torch::Tensor walls = (label == kWall).nonzero().squeeze(1);
  t.num_wall = walls.size(0);
  if (t.num_wall > 0) {
    const torch::Tensor e = torch::matmul(SurfelNormals(quats.index_select(0, walls)), ng).abs();
    t.wall = options.weight_walls ? (e * semantics.index_select(0, walls).select(1, kWall)).mean() : e.mean();
  }
  return t;
}

torch::Tensor Structure2dLoss(const torch::Tensor& normal, const torch::Tensor& surface_normal,
                              const torch::Tensor& semantics, const torch::Tensor& gravity, double lambda_wall,
                              double lambda_horizontal) {
  ATLASGS_CHECK(normal.dim() == 3 && normal.size(2) == 3 && surface_normal.sizes() == normal.sizes() &&
                    semantics.dim() == 3 && semantics.size(2) == kNumSemanticClasses &&
                    semantics.size(0) == normal.size(0) && semantics.size(1) == normal.size(1),
                "Structure2dLoss: normal maps must be [H,W,3] and semantics [H,W,4] of the same size");
  const torch::Tensor w_wall = semantics.select(2, kWall);
  const torch::Tensor w_hor = semantics.select(2, kFloor) + semantics.select(2, kCeiling);
  const torch::Tensor e_r = torch::matmul(normal, gravity).abs();
  const torch::Tensor e_s = torch::matmul(surface_normal, gravity).abs();
  auto interior = [](const torch::Tensor& m) { return m.slice(0, 1, m.size(0) - 1).slice(1, 1, m.size(1) - 1).mean(); };
  const torch::Tensor wall = (e_r * w_wall).mean() + interior(e_s * w_wall);
  const torch::Tensor hor = ((1 - e_r) * w_hor).mean() + interior((1 - e_s) * w_hor);
  return lambda_wall * wall + lambda_horizontal * hor;
}

void WallDirectionOptions::Validate() const {
  ATLASGS_CHECK(max_directions >= 1, "wall directions: max_directions must be >= 1");
  ATLASGS_CHECK(bin_deg > 0 && bin_deg <= 10, "wall directions: bin_deg must be in (0, 10]");
  ATLASGS_CHECK(smoothing_deg >= 0 && min_separation_deg > 0 && window_deg > 0, "wall directions: angles must be > 0");
  ATLASGS_CHECK(min_peak_fraction >= 0 && min_peak_fraction <= 1, "wall directions: min_peak_fraction in [0, 1]");
  ATLASGS_CHECK(max_vertical_cos > 0 && max_vertical_cos <= 1, "wall directions: max_vertical_cos in (0, 1]");
  ATLASGS_CHECK(assign_deg > 0 && assign_deg <= 90, "wall directions: assign_deg in (0, 90]");
}

std::vector<Eigen::Vector3d> ClusterWallDirections(const torch::Tensor& normals, const torch::Tensor& weights,
                                                   const Eigen::Vector3d& gravity, const WallDirectionOptions& opt) {
  opt.Validate();
  torch::NoGradGuard g;
  const Eigen::Vector3d up = gravity.normalized();
  // Horizontal basis (u, v, up) right-handed.
  Eigen::Vector3d u = std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  u = (u - u.dot(up) * up).normalized();
  const Eigen::Vector3d v = up.cross(u);
  const torch::Tensor nd = normals.detach().to(torch::kFloat64).contiguous();
  const torch::Tensor wd = weights.defined() ? weights.detach().to(torch::kFloat64).contiguous()
                                             : torch::ones({nd.size(0)}, torch::kFloat64);
  auto n_acc = nd.accessor<double, 2>();
  auto w_acc = wd.accessor<double, 1>();
  // Doubled angle phi = 2 theta in [0, 2 pi): a wall direction modulo 180 deg.
  std::vector<double> phi, w;
  for (int64_t i = 0; i < nd.size(0); ++i) {
    const Eigen::Vector3d n(n_acc[i][0], n_acc[i][1], n_acc[i][2]);
    const double len = n.norm();
    if (!(len > 1e-9) || !(w_acc[i] > 0)) continue;
    if (std::abs(n.dot(up)) / len > opt.max_vertical_cos) continue;
    double a = 2 * std::atan2(n.dot(v), n.dot(u));
    a = std::fmod(a + 4 * M_PI, 2 * M_PI);
    phi.push_back(a);
    w.push_back(w_acc[i]);
  }
  std::vector<Eigen::Vector3d> dirs;
  if (phi.empty()) return dirs;
  const int bins = std::max(2, static_cast<int>(std::lround(180.0 / opt.bin_deg)));
  const double bin = 2 * M_PI / bins;  // in doubled-angle units
  std::vector<double> hist(bins, 0.0), smooth(bins, 0.0);
  for (size_t i = 0; i < phi.size(); ++i) hist[std::min(bins - 1, static_cast<int>(phi[i] / bin))] += w[i];
  const double sigma_bins = opt.smoothing_deg / opt.bin_deg;
  const int reach = static_cast<int>(std::ceil(3 * sigma_bins));
  for (int b = 0; b < bins; ++b)
    for (int o = -reach; o <= reach; ++o) {
      const double k = sigma_bins > 0 ? std::exp(-0.5 * o * o / (sigma_bins * sigma_bins)) : (o == 0);
      smooth[b] += k * hist[((b + o) % bins + bins) % bins];
    }
  // Greedy peaks: highest remaining bin, then suppress +-min_separation around it.
  std::vector<bool> suppressed(bins, false);
  const int sep = static_cast<int>(std::ceil(opt.min_separation_deg / opt.bin_deg));
  const int win = static_cast<int>(std::ceil(opt.window_deg / opt.bin_deg));
  double first = -1;
  for (int k = 0; k < opt.max_directions; ++k) {
    int best = -1;
    for (int b = 0; b < bins; ++b)
      if (!suppressed[b] && (best < 0 || smooth[b] > smooth[best])) best = b;
    if (best < 0 || smooth[best] <= 0) break;
    if (first < 0) first = smooth[best];
    if (smooth[best] < opt.min_peak_fraction * first) break;
    for (int o = -sep; o <= sep; ++o) suppressed[((best + o) % bins + bins) % bins] = true;
    // Refine: weighted circular mean of the doubled angles within the window.
    const double centre = (best + 0.5) * bin, half = (win + 0.5) * bin;
    double sx = 0, sy = 0;
    for (size_t i = 0; i < phi.size(); ++i) {
      const double diff = std::remainder(phi[i] - centre, 2 * M_PI);
      if (std::abs(diff) > half) continue;
      sx += w[i] * std::cos(phi[i]);
      sy += w[i] * std::sin(phi[i]);
    }
    const double a = (sx == 0 && sy == 0 ? centre : std::atan2(sy, sx)) / 2;
    dirs.push_back(std::cos(a) * u + std::sin(a) * v);
  }
  return dirs;
}

torch::Tensor WallDirectionLoss(const torch::Tensor& normals, const torch::Tensor& directions, double assign_deg) {
  if (normals.size(0) == 0 || directions.size(0) == 0) return torch::zeros({}, normals.options());
  const torch::Tensor best = torch::matmul(normals, directions.t()).abs().amax(1);  // [M]
  const torch::Tensor assigned = (best.detach() >= std::cos(assign_deg * M_PI / 180)).nonzero().squeeze(1);
  if (assigned.size(0) == 0) return torch::zeros({}, normals.options());
  return (1 - best.index_select(0, assigned)).mean();
}

}  // namespace atlasgs
