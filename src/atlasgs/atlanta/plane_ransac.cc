#include "atlasgs/atlanta/plane_ransac.h"

#include <Eigen/Eigenvalues>
#include <random>

#include "atlasgs/util/error.h"

namespace atlasgs {

void PlaneRansacOptions::Validate() const {
  ATLASGS_CHECK(threshold > 0, "RANSAC threshold must be > 0");
  ATLASGS_CHECK(iterations > 0 && samples_per_iteration > 0, "RANSAC budget must be > 0");
}

PlaneFit FitPlaneRansac(const std::vector<Eigen::Vector3d>& pts, const PlaneRansacOptions& opt) {
  opt.Validate();
  PlaneFit fit;
  fit.points = static_cast<int64_t>(pts.size());
  if (pts.size() < 3) return fit;
  const int64_t n = fit.points;
  const int64_t hypotheses = int64_t{opt.iterations} * opt.samples_per_iteration;
  // Draw every triplet up front from one seeded stream, then score hypotheses in parallel.
  std::mt19937_64 rng(opt.seed);
  std::uniform_int_distribution<int64_t> pick(0, n - 1);
  std::vector<std::array<int64_t, 3>> triplets(hypotheses);
  for (auto& t : triplets) t = {pick(rng), pick(rng), pick(rng)};
  // Subsample the scoring set for very large clouds (the count is a ranking, not the output).
  std::vector<int64_t> eval;
  const int64_t max_eval = 20000;
  if (n <= max_eval) {
    eval.resize(n);
    for (int64_t i = 0; i < n; ++i) eval[i] = i;
  } else {
    for (int64_t i = 0; i < max_eval; ++i) eval.push_back(pick(rng));
  }
  std::vector<int64_t> score(hypotheses, -1);
#pragma omp parallel for schedule(static)
  for (int64_t h = 0; h < hypotheses; ++h) {
    const auto& t = triplets[h];
    const Eigen::Vector3d nrm = (pts[t[1]] - pts[t[0]]).cross(pts[t[2]] - pts[t[0]]);
    const double len = nrm.norm();
    if (len < 1e-12) continue;
    const Eigen::Vector3d u = nrm / len;
    const double d = -u.dot(pts[t[0]]);
    int64_t c = 0;
    for (int64_t i : eval) c += std::abs(u.dot(pts[i]) + d) < opt.threshold;
    score[h] = c;
  }
  int64_t best = -1;
  for (int64_t h = 0; h < hypotheses; ++h)
    if (score[h] > (best >= 0 ? score[best] : -1)) best = h;
  if (best < 0) return fit;
  const auto& t = triplets[best];
  Eigen::Vector3d u = (pts[t[1]] - pts[t[0]]).cross(pts[t[2]] - pts[t[0]]).normalized();
  double d = -u.dot(pts[t[0]]);
  // Refine on the inliers of the full set.
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  int64_t inliers = 0;
  for (const auto& p : pts) {
    if (std::abs(u.dot(p) + d) >= opt.threshold) continue;
    const Eigen::Vector4d h(p.x(), p.y(), p.z(), 1.0);
    m += h * h.transpose();
    ++inliers;
  }
  if (inliers >= 3) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(m);
    const Eigen::Vector4d v = es.eigenvectors().col(0);  // smallest eigenvalue
    const double len = v.head<3>().norm();
    if (len > 1e-12) {
      u = v.head<3>() / len;
      d = v[3] / len;
    }
  }
  fit.normal = u;
  fit.offset = d;
  fit.inliers = 0;
  for (const auto& p : pts) fit.inliers += std::abs(u.dot(p) + d) < opt.threshold;
  fit.ok = true;
  return fit;
}

}  // namespace atlasgs
