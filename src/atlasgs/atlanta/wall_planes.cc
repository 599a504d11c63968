#include "atlasgs/atlanta/wall_planes.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "atlasgs/atlanta/structure_losses.h"  // MatrixTensor
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

struct Vote {
  double offset, weight;
};

// Weighted median of votes sorted by offset.
double WeightedMedian(const std::vector<Vote>& v) {
  double total = 0;
  for (const Vote& e : v) total += e.weight;
  double acc = 0;
  for (const Vote& e : v) {
    acc += e.weight;
    if (acc >= total / 2) return e.offset;
  }
  return v.back().offset;
}

// Index of the assigned plane per row (-1: none): normal within assign_deg of its direction, offset
// within its tolerance (or within row_tolerance [M], when defined), the nearest such plane. cos_abs,
// dist: [M,K].
torch::Tensor Assign(const torch::Tensor& cos_abs, const torch::Tensor& dist, const torch::Tensor& tolerance,
                     double assign_deg, const torch::Tensor& row_tolerance = {}) {
  torch::NoGradGuard g;
  torch::Tensor tol = tolerance.unsqueeze(0);
  if (row_tolerance.defined()) tol = torch::maximum(tol, row_tolerance.unsqueeze(1));
  const torch::Tensor valid = (cos_abs >= std::cos(assign_deg * M_PI / 180)) & (dist <= tol);
  const torch::Tensor score = torch::where(valid, dist, torch::full_like(dist, std::numeric_limits<double>::infinity()));
  const auto [best, idx] = score.min(1);
  return torch::where(torch::isfinite(best), idx, torch::full_like(idx, -1));
}

// Per row, |x . dir - offset| to the row's own plane (rows_planes: [R,5], one plane per row).
torch::Tensor Distance(const torch::Tensor& x, const torch::Tensor& rows_planes) {
  return ((x * rows_planes.slice(1, 0, 3)).sum(1) - rows_planes.select(1, 3)).abs();
}

}  // namespace

void WallPlaneOptions::Validate() const {
  ATLASGS_CHECK(assign_deg > 0 && assign_deg <= 90, "wall planes: assign_deg must be in (0, 90]");
  ATLASGS_CHECK(min_distance_m > 0 && max_distance_m >= min_distance_m && hypothesis_m > 0,
                "wall planes: need 0 < min_distance_m <= max_distance_m and hypothesis_m > 0");
  ATLASGS_CHECK(tolerance_sigmas > 0, "wall planes: tolerance_sigmas must be > 0");
  ATLASGS_CHECK(max_vertical_cos > 0 && max_vertical_cos <= 1, "wall planes: max_vertical_cos in (0, 1]");
  ATLASGS_CHECK(hypotheses >= 1 && score_rows >= 1, "wall planes: hypotheses and score_rows must be >= 1");
  ATLASGS_CHECK(min_support >= 0 && min_support <= 1, "wall planes: min_support must be in [0, 1]");
  ATLASGS_CHECK(max_planes >= 1, "wall planes: max_planes must be >= 1");
}

std::vector<WallPlane> ClusterWallPlanes(const torch::Tensor& means, const torch::Tensor& normals,
                                         const torch::Tensor& weights, const Eigen::Vector3d& gravity,
                                         const WallPlaneOptions& o) {
  o.Validate();
  ATLASGS_CHECK(means.dim() == 2 && means.size(1) == 3 && normals.sizes() == means.sizes(),
                "ClusterWallPlanes: means and normals must be [M,3]");
  std::vector<WallPlane> planes;
  torch::NoGradGuard g;
  const torch::Tensor m = means.detach().to(torch::kFloat64).contiguous();
  const torch::Tensor n = normals.detach().to(torch::kFloat64).contiguous();
  const torch::Tensor w = weights.defined() ? weights.detach().to(torch::kFloat64).reshape({-1}).contiguous()
                                            : torch::ones({m.size(0)}, torch::kFloat64);
  auto ma = m.accessor<double, 2>(), na = n.accessor<double, 2>();
  auto wa = w.accessor<double, 1>();
  // Horizontal basis (u, v) and every usable row in it: 2D position, unit horizontal normal, weight.
  const Eigen::Vector3d up = gravity.normalized();
  Eigen::Vector3d u = std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  u = (u - u.dot(up) * up).normalized();
  const Eigen::Vector3d v = up.cross(u);
  struct Row {
    Eigen::Vector2d x, h;
    double w;
  };
  std::vector<Row> rows;
  double total = 0;
  for (int64_t i = 0; i < m.size(0); ++i) {
    const Eigen::Vector3d ni(na[i][0], na[i][1], na[i][2]);
    const double len = ni.norm();
    if (!(len > 1e-9) || !(wa[i] > 0) || !std::isfinite(wa[i])) continue;
    total += wa[i];
    if (std::abs(ni.dot(up)) / len > o.max_vertical_cos) continue;
    const Eigen::Vector3d xi(ma[i][0], ma[i][1], ma[i][2]);
    rows.push_back({{xi.dot(u), xi.dot(v)}, Eigen::Vector2d(ni.dot(u), ni.dot(v)).normalized(), wa[i]});
  }
  if (rows.empty() || !(total > 0)) return planes;
  const double min_cos = std::cos(o.assign_deg * M_PI / 180);
  std::mt19937_64 rng(o.seed);
  std::vector<char> used(rows.size(), 0);
  auto compatible = [&](const Row& r, const Eigen::Vector2d& h) { return std::abs(r.h.dot(h)) >= min_cos; };
  while (static_cast<int>(planes.size()) < o.max_planes) {
    std::vector<size_t> left;
    for (size_t i = 0; i < rows.size(); ++i)
      if (!used[i]) left.push_back(i);
    if (left.empty()) break;
    // Hypotheses: the vertical plane through a random row with that row's normal, scored by the
    // weight of the rows within hypothesis_m of it with a compatible normal (on a subsample).
    std::vector<size_t> probe = left;
    if (probe.size() > static_cast<size_t>(o.score_rows)) {
      std::shuffle(probe.begin(), probe.end(), rng);
      probe.resize(o.score_rows);
    }
    std::uniform_int_distribution<size_t> pick(0, probe.size() - 1);
    double best_score = -1;
    Eigen::Vector2d best_h = Eigen::Vector2d::UnitX();  // set by the first hypothesis (score >= 0 > -1)
    double best_o = 0;
    for (int k = 0; k < o.hypotheses; ++k) {
      const Row& seed = rows[probe[pick(rng)]];
      const double off = seed.h.dot(seed.x);
      double score = 0;
      for (size_t j : probe)
        if (std::abs(seed.h.dot(rows[j].x) - off) < o.hypothesis_m && compatible(rows[j], seed.h)) score += rows[j].w;
      if (score > best_score) best_score = score, best_h = seed.h, best_o = off;
    }
    // Refine twice on all remaining rows within max_distance_m: the direction of least spread of
    // their positions (weighted 2D PCA; sign kept), the weighted median offset, the tolerance.
    Eigen::Vector2d h = best_h;
    double off = best_o, tol = o.max_distance_m;
    std::vector<size_t> near;
    for (int pass = 0; pass < 2; ++pass) {
      near.clear();
      for (size_t i : left)
        if (std::abs(h.dot(rows[i].x) - off) <= (pass == 0 ? o.max_distance_m : tol) && compatible(rows[i], h))
          near.push_back(i);
      if (near.size() < 3) break;
      double sw = 0;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (size_t i : near) sw += rows[i].w, mean += rows[i].w * rows[i].x;
      mean /= sw;
      Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
      for (size_t i : near) cov += rows[i].w * (rows[i].x - mean) * (rows[i].x - mean).transpose();
      // The eigenvector of the smallest eigenvalue (solver: ascending order), sign kept; only when the
      // rows form a strip (spread along it at least 3x across): a small blob has no direction.
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
      const Eigen::Vector2d e = eig.eigenvectors().col(0);
      if (eig.eigenvalues()(1) > 9 * eig.eigenvalues()(0) && e.allFinite()) h = (e.dot(h) < 0 ? -e : e).normalized();
      std::vector<Vote> votes;
      for (size_t i : near) votes.push_back({h.dot(rows[i].x), rows[i].w});
      std::sort(votes.begin(), votes.end(), [](const Vote& a, const Vote& b) { return a.offset < b.offset; });
      off = WeightedMedian(votes);
      std::vector<Vote> dev;
      for (const Vote& e2 : votes) dev.push_back({std::abs(e2.offset - off), e2.weight});
      std::sort(dev.begin(), dev.end(), [](const Vote& a, const Vote& b) { return a.offset < b.offset; });
      tol = std::clamp(o.tolerance_sigmas * 1.4826 * WeightedMedian(dev), o.min_distance_m, o.max_distance_m);
    }
    double within = 0;
    for (size_t i : left)
      if (std::abs(h.dot(rows[i].x) - off) <= tol && compatible(rows[i], h)) within += rows[i].w, used[i] = 1;
    if (within / total < o.min_support) break;  // the strongest hypothesis left is too weak
    WallPlane p;
    p.normal = (h.x() * u + h.y() * v).normalized();
    p.offset = off;
    p.tolerance = tol;
    p.support = within / total;
    planes.push_back(p);
  }
  return planes;
}

std::optional<double> HorizontalPlaneOffset(const torch::Tensor& means, const torch::Tensor& normals,
                                            const torch::Tensor& weights, const Eigen::Vector3d& gravity,
                                            double assign_deg, int min_rows) {
  torch::NoGradGuard g;
  if (means.size(0) == 0) return std::nullopt;
  const Eigen::Vector3d up = gravity.normalized();
  const torch::Tensor gt = torch::tensor({up.x(), up.y(), up.z()}, torch::kFloat64);
  const torch::Tensor n = normals.to(torch::kFloat64);
  const torch::Tensor cos_abs = (torch::matmul(n, gt) / n.norm(2, 1).clamp_min(1e-12)).abs();
  const torch::Tensor keep = (cos_abs >= std::cos(assign_deg * M_PI / 180)).nonzero().squeeze(1);
  if (keep.size(0) < min_rows) return std::nullopt;
  const torch::Tensor off = torch::matmul(means.to(torch::kFloat64).index_select(0, keep), gt).contiguous();
  const torch::Tensor w = weights.defined() && weights.numel() > 0
                              ? weights.to(torch::kFloat64).index_select(0, keep).contiguous()
                              : torch::ones({keep.size(0)}, torch::kFloat64);
  std::vector<Vote> votes(static_cast<size_t>(keep.size(0)));
  for (size_t i = 0; i < votes.size(); ++i) votes[i] = {off.data_ptr<double>()[i], w.data_ptr<double>()[i]};
  auto by_offset = [](const Vote& a, const Vote& b) { return a.offset < b.offset; };
  std::sort(votes.begin(), votes.end(), by_offset);
  double offset = WeightedMedian(votes);
  // One-sided outliers (table tops above a floor) shift a median by a fraction of the floor's own
  // spread: re-take it twice over the rows within 3 robust sigmas (1.4826 MAD) of the last one.
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<Vote> dev;
    for (const Vote& v : votes) dev.push_back({std::abs(v.offset - offset), v.weight});
    std::sort(dev.begin(), dev.end(), by_offset);
    const double window = 3 * 1.4826 * WeightedMedian(dev);
    std::vector<Vote> near;
    for (const Vote& v : votes)
      if (std::abs(v.offset - offset) <= window) near.push_back(v);
    if (near.empty()) break;
    offset = WeightedMedian(near);
  }
  return offset;
}

torch::Tensor WallPlaneTensor(const std::vector<WallPlane>& planes, torch::Dtype dtype) {
  std::vector<double> v;
  for (const WallPlane& p : planes)
    v.insert(v.end(), {p.normal.x(), p.normal.y(), p.normal.z(), p.offset, p.tolerance});
  return torch::tensor(v, torch::kFloat64).view({static_cast<int64_t>(planes.size()), 5}).to(dtype);
}

torch::Tensor WallPlanesInCamera(const torch::Tensor& planes, const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  if (planes.size(0) == 0) return planes;
  const torch::Tensor rot = MatrixTensor(r, planes.scalar_type());
  const torch::Tensor tr = torch::tensor({t.x(), t.y(), t.z()}, torch::kFloat64).to(planes.dtype());
  const torch::Tensor n_c = torch::matmul(planes.slice(1, 0, 3), rot.t());  // rows R n
  const torch::Tensor o_c = planes.select(1, 3) + torch::matmul(n_c, tr);
  return torch::cat({n_c, o_c.unsqueeze(1), planes.slice(1, 4, 5)}, 1);
}

// The assignment runs without a graph on the detached inputs, and the loss only on the assigned
// rows against their own plane: the [M,K] products need no backward, and the backward of one
// index_select per input replaces that of the [M,K] gathers (the planes are constants).
torch::Tensor WallPlaneLoss3d(const torch::Tensor& means, const torch::Tensor& normals, const torch::Tensor& planes,
                              double assign_deg) {
  const torch::Tensor zero = torch::zeros({}, means.options());
  if (means.size(0) == 0 || planes.size(0) == 0) return zero;
  torch::Tensor rows, k;
  {
    torch::NoGradGuard g;
    const torch::Tensor dirs = planes.slice(1, 0, 3);
    const torch::Tensor cos_abs = torch::matmul(normals.detach(), dirs.t()).abs();                          // [M,K]
    const torch::Tensor dist = (torch::matmul(means.detach(), dirs.t()) - planes.select(1, 3).unsqueeze(0)).abs();  // [M,K]
    const torch::Tensor idx = Assign(cos_abs, dist, planes.select(1, 4), assign_deg);
    rows = (idx >= 0).nonzero().squeeze(1);
    k = idx.index_select(0, rows);
  }
  if (rows.size(0) == 0) return zero;
  const torch::Tensor own = planes.index_select(0, k);  // [R,5]
  const torch::Tensor c = (normals.index_select(0, rows) * own.slice(1, 0, 3)).sum(1).abs();
  return (1 - c).mean() + Distance(means.index_select(0, rows), own).mean();
}

torch::Tensor WallPlaneLoss2d(const torch::Tensor& points, const torch::Tensor& normals, const torch::Tensor& wall,
                              const torch::Tensor& planes, double assign_deg, double relative_tolerance) {
  ATLASGS_CHECK(points.dim() == 3 && points.size(2) == 3 && normals.sizes() == points.sizes() &&
                    wall.dim() == 2 && wall.size(0) == points.size(0) && wall.size(1) == points.size(1),
                "WallPlaneLoss2d: points and normals must be [H,W,3] and the wall mask [H,W]");
  const torch::Tensor zero = torch::zeros({}, points.options());
  if (planes.size(0) == 0) return zero;
  torch::Tensor pix, k;
  {
    torch::NoGradGuard g;
    const torch::Tensor flat = points.detach().reshape({-1, 3});
    pix = (wall & (points.detach().select(2, 2) > 0)).reshape({-1}).nonzero().squeeze(1);
    if (pix.size(0) == 0) return zero;
    const torch::Tensor x = flat.index_select(0, pix);
    const torch::Tensor n = normals.detach().reshape({-1, 3}).index_select(0, pix);
    const torch::Tensor dirs = planes.slice(1, 0, 3);
    const torch::Tensor dist = (torch::matmul(x, dirs.t()) - planes.select(1, 3).unsqueeze(0)).abs();  // [P,K]
    const torch::Tensor row_tolerance = relative_tolerance > 0 ? relative_tolerance * x.select(1, 2) : torch::Tensor();
    const torch::Tensor idx =
        Assign(torch::matmul(n, dirs.t()).abs(), dist, planes.select(1, 4), assign_deg, row_tolerance);
    const torch::Tensor rows = (idx >= 0).nonzero().squeeze(1);
    pix = pix.index_select(0, rows);
    k = idx.index_select(0, rows);
  }
  if (pix.size(0) == 0) return zero;
  const torch::Tensor x = points.reshape({-1, 3}).index_select(0, pix);
  return (Distance(x, planes.index_select(0, k)) / x.select(1, 2)).mean();
}

}  // namespace atlasgs
