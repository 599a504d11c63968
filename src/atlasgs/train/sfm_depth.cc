#include "atlasgs/train/sfm_depth.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Dense>

#include "atlasgs/util/median.h"

namespace atlasgs {
namespace {

bool FitAffine(const std::vector<DepthSample>& s, const std::vector<char>& use, const AffineRidge& ridge, double* a,
               double* b) {
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (!use[i]) continue;
    n += 1;
    sx += s[i].prior;
    sy += s[i].z;
    sxx += s[i].prior * s[i].prior;
    sxy += s[i].prior * s[i].z;
  }
  if (n < 2 && ridge.weight <= 0) return false;
  if (n < 1) return false;
  // Normal equations [sxx sx; sx n] [a b]^T = [sxy sy]^T, plus the ridge's diagonal.
  const double mean_p = sx / n, lambda = n * ridge.weight;
  const double m00 = sxx + lambda * mean_p * mean_p, m01 = sx, m11 = n + lambda;
  const double r0 = sxy + lambda * mean_p * mean_p * ridge.scale, r1 = sy + lambda * ridge.shift;
  const double det = m00 * m11 - m01 * m01;
  if (std::abs(det) < 1e-12 * std::max(1.0, m00 * m11)) return false;
  *a = (r0 * m11 - m01 * r1) / det;
  *b = (m00 * r1 - m01 * r0) / det;
  return true;
}

// One round of the robust fits' trimming: keep the samples whose residual is within
// max(3 * 1.4826 * MAD of the kept ones, floor_threshold). Returns whether the kept set changed.
bool KeepInliers(const std::vector<double>& residuals, double floor_threshold, std::vector<char>* use) {
  std::vector<double> in_res;
  for (size_t i = 0; i < residuals.size(); ++i)
    if ((*use)[i]) in_res.push_back(residuals[i]);
  const double threshold = std::max(3 * 1.4826 * Median(in_res), floor_threshold);
  bool changed = false;
  for (size_t i = 0; i < residuals.size(); ++i) {
    const char keep = residuals[i] <= threshold;
    changed |= keep != (*use)[i];
    (*use)[i] = keep;
  }
  return changed;
}

// Robust start of the affine fit: of up to kPairs lines z = s * prior + t through two samples, the
// one with the least median relative residual |s p + t - z| / z (least median of squares,
// Rousseeuw 1984), evaluated on at most kMedianSamples samples. It survives up to half the samples
// being gross outliers (COLMAP points on a plain road, metres off), where a least-squares start
// lands between the inliers and the outliers and the trimming keeps the wrong side. Marks in `use`
// the samples that are not gross outliers of it; false if no pair gives s > 0.
bool LeastMedianStart(const std::vector<DepthSample>& s, std::vector<char>* use) {
  constexpr int kPairs = 400, kMedianSamples = 1500;
  // Only gross outliers are set aside (beyond 5 robust sigmas and 5 %): the trimming that follows
  // then starts from nearly every sample where the data are clean, as it did without this start,
  // and a tighter start would settle on a tighter, start-dependent subset.
  constexpr double kGross = 5, kGrossMin = 0.05;
  const size_t n = s.size();
  const size_t stride = std::max<size_t>(1, n / kMedianSamples);
  uint64_t state = 0x9e3779b97f4a7c15ULL ^ n;  // deterministic: the same samples give the same start
  auto next = [&state]() {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return state >> 33;
  };
  std::vector<double> rel;
  double best = INFINITY, best_a = 0, best_b = 0;
  for (int k = 0; k < kPairs; ++k) {
    const size_t i = next() % n, j = next() % n;
    const double dp = s[j].prior - s[i].prior;
    if (!(std::abs(dp) > 1e-6 * std::max(1.0, std::abs(s[i].prior)))) continue;
    const double a = (s[j].z - s[i].z) / dp, b = s[i].z - a * s[i].prior;
    if (!(a > 0) || !std::isfinite(b)) continue;
    rel.clear();
    for (size_t m = 0; m < n; m += stride) rel.push_back(std::abs(a * s[m].prior + b - s[m].z) / s[m].z);
    const double med = Median(rel);
    if (med < best) best = med, best_a = a, best_b = b;
  }
  if (!(best < INFINITY)) return false;
  const double threshold = std::max(kGross * 1.4826 * best, kGrossMin);
  int kept = 0;
  for (size_t m = 0; m < n; ++m) {
    (*use)[m] = std::abs(best_a * s[m].prior + best_b - s[m].z) <= threshold * s[m].z;
    kept += (*use)[m];
  }
  return kept >= 2;
}

}  // namespace

DepthAlignment FitDepthSamples(const std::vector<DepthSample>& samples, int min_inliers, const AffineRidge& ridge) {
  DepthAlignment out;
  out.points = static_cast<int>(samples.size());
  if (samples.empty()) return out;
  std::vector<double> zs;
  for (const auto& s : samples) zs.push_back(s.z);
  out.median_depth = Median(zs);
  const double floor_threshold = 0.005 * out.median_depth;
  // The trimming from a start set to its fixed point; false if a fit is degenerate.
  auto refine = [&](std::vector<char>* use, double* a, double* b) {
    for (int round = 0; round < 9; ++round) {
      if (!FitAffine(samples, *use, ridge, a, b)) return false;
      std::vector<double> res(samples.size());
      for (size_t i = 0; i < samples.size(); ++i) res[i] = std::abs(*a * samples[i].prior + *b - samples[i].z);
      if (!KeepInliers(res, floor_threshold, use)) break;
    }
    return true;
  };
  auto median_relative_residual = [&](double a, double b) {
    std::vector<double> rel;
    for (const auto& s : samples) rel.push_back(std::abs(a * s.prior + b - s.z) / s.z);
    return Median(rel);
  };
  std::vector<char> use(samples.size(), 1);
  double a = 1, b = 0;
  if (!refine(&use, &a, &b)) return out;
  // The trimming from every sample settles between inliers and outliers when many points are far
  // off; the same trimming from the least-median start (gross outliers set aside) is kept instead
  // when it fits the samples clearly better (median relative residual over all of them below 3/4
  // of the other's); on clean samples both ends agree and the first is kept.
  constexpr size_t kLeastMedianMinSamples = 10;
  constexpr double kClearlyBetter = 0.75;
  std::vector<char> use_lm(samples.size(), 1);
  double a_lm = 1, b_lm = 0;
  if (ridge.weight <= 0 && samples.size() >= kLeastMedianMinSamples && LeastMedianStart(samples, &use_lm) &&
      refine(&use_lm, &a_lm, &b_lm) &&
      median_relative_residual(a_lm, b_lm) < kClearlyBetter * median_relative_residual(a, b)) {
    use = std::move(use_lm);
    a = a_lm;
    b = b_lm;
  }
  double sq = 0;
  out.inliers = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!use[i]) continue;
    const double r = a * samples[i].prior + b - samples[i].z;
    sq += r * r;
    ++out.inliers;
  }
  out.scale = a;
  out.shift = b;
  out.rms = out.inliers > 0 ? std::sqrt(sq / out.inliers) : 0;
  out.ok = out.inliers >= min_inliers && a > 0;
  out.inlier = std::move(use);
  return out;
}

std::vector<DepthSample> SfmDepthSamples(const Frame& frame, int frame_index, const PointCloud& points,
                                         std::vector<int>* point_ids) {
  std::vector<DepthSample> samples;
  if (point_ids) point_ids->clear();
  if (!frame.HasDepth()) return samples;
  const torch::Tensor prior = frame.Depth().contiguous();
  const float* d = prior.data_ptr<float>();
  const int w = static_cast<int>(prior.size(1)), h = static_cast<int>(prior.size(0));
  for (size_t i = 0; i < points.size(); ++i) {
    if (points.HasTracks()) {
      const auto& t = points.tracks[i];
      if (std::find(t.begin(), t.end(), static_cast<uint32_t>(frame_index)) == t.end()) continue;
    }
    const Eigen::Vector3d p = frame.camera.Project(points.xyz[i]);
    if (p.z() <= 0) continue;
    const int x = static_cast<int>(std::floor(p.x())), y = static_cast<int>(std::floor(p.y()));
    if (x < 0 || y < 0 || x >= w || y >= h) continue;
    const float prior_depth = d[static_cast<int64_t>(y) * w + x];
    if (!(prior_depth > 0)) continue;
    samples.push_back({prior_depth, p.z(), p.x(), p.y()});
    if (point_ids) point_ids->push_back(static_cast<int>(i));
  }
  return samples;
}

DepthAlignment FitDepthPriorToPoints(const Frame& frame, int frame_index, const PointCloud& points, int min_points,
                                     const std::vector<DepthSample>& extra) {
  std::vector<int> ids;
  std::vector<DepthSample> samples = SfmDepthSamples(frame, frame_index, points, &ids);
  samples.insert(samples.end(), extra.begin(), extra.end());  // after the SfM ones: ids index the first
  if (static_cast<int>(samples.size()) < min_points) {
    DepthAlignment out;
    out.points = static_cast<int>(samples.size());
    return out;
  }
  DepthAlignment out = FitDepthSamples(samples, min_points);
  out.point_ids = std::move(ids);
  return out;
}

namespace {

// Bilinear interpolation weights of pixel (x, y) on the map's grid: node indices and weights.
struct NodeWeights {
  int index[4];
  double weight[4];
};

NodeWeights WeightsAt(const SmoothAffineMap& m, double x, double y) {
  const double gx = std::clamp(x / m.cell_w, 0.0, m.nodes_x - 1.0), gy = std::clamp(y / m.cell_h, 0.0, m.nodes_y - 1.0);
  const int x0 = std::min(static_cast<int>(gx), m.nodes_x - 2), y0 = std::min(static_cast<int>(gy), m.nodes_y - 2);
  const double fx = gx - x0, fy = gy - y0;
  NodeWeights w;
  w.index[0] = y0 * m.nodes_x + x0;
  w.index[1] = w.index[0] + 1;
  w.index[2] = w.index[0] + m.nodes_x;
  w.index[3] = w.index[2] + 1;
  w.weight[0] = (1 - fx) * (1 - fy);
  w.weight[1] = fx * (1 - fy);
  w.weight[2] = (1 - fx) * fy;
  w.weight[3] = fx * fy;
  return w;
}

}  // namespace

double SmoothAffineMap::Apply(double x, double y, double prior) const {
  const NodeWeights w = WeightsAt(*this, x, y);
  double s = 0, t = 0;
  for (int k = 0; k < 4; ++k) {
    s += w.weight[k] * scale[w.index[k]];
    t += w.weight[k] * shift[w.index[k]];
  }
  return s * prior + t;
}

torch::Tensor SmoothAffineMap::Map(const torch::Tensor& prior) const {
  const torch::Tensor p = prior.to(torch::kFloat32).contiguous();
  torch::Tensor out = torch::zeros_like(p);
  const int h = static_cast<int>(p.size(0)), w = static_cast<int>(p.size(1));
  const float* in = p.data_ptr<float>();
  float* o = out.data_ptr<float>();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float d = in[static_cast<int64_t>(y) * w + x];
      if (d > 0) o[static_cast<int64_t>(y) * w + x] = static_cast<float>(Apply(x + 0.5, y + 0.5, d));
    }
  return out;
}

SmoothAffineMap FitSmoothAffine(const std::vector<DepthSample>& samples, int width, int height,
                                const DepthAlignment& global, const SmoothAffineOptions& o) {
  SmoothAffineMap m;
  const double spacing = o.node_spacing * std::max(width, height);
  m.nodes_x = std::max(2, static_cast<int>(std::round(width / spacing)) + 1);
  m.nodes_y = std::max(2, static_cast<int>(std::round(height / spacing)) + 1);
  m.cell_w = static_cast<double>(width) / (m.nodes_x - 1);
  m.cell_h = static_cast<double>(height) / (m.nodes_y - 1);
  const int k = m.nodes_x * m.nodes_y;
  if (static_cast<int>(samples.size()) < 4 * k) return {};
  std::vector<double> priors;
  for (const auto& s : samples) priors.push_back(s.prior);
  const double p0 = Median(priors);  // scales the scale unknowns to metres, as the shift
  std::vector<NodeWeights> weights;
  for (const auto& s : samples) weights.push_back(WeightsAt(m, s.x, s.y));
  // Start from the global fit's inliers (when it was fitted to these samples): its robust start
  // has already set the gross outliers aside.
  std::vector<char> use = global.inlier.size() == samples.size() ? global.inlier : std::vector<char>(samples.size(), 1);
  Eigen::VectorXd sol(2 * k);
  std::vector<double> z_all;
  for (const auto& s : samples) z_all.push_back(s.z);
  const double floor_threshold = 0.005 * Median(z_all);
  for (int round = 0; round < 9; ++round) {
    // Unknowns: u = (s_k p0, t_k); a sample's model sum_k w_k (s_k prior + t_k).
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(2 * k, 2 * k);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(2 * k);
    int n = 0;
    for (size_t i = 0; i < samples.size(); ++i) {
      if (!use[i]) continue;
      ++n;
      double row[8];
      int col[8];
      for (int j = 0; j < 4; ++j) {
        col[j] = 2 * weights[i].index[j];
        row[j] = weights[i].weight[j] * samples[i].prior / p0;
        col[4 + j] = col[j] + 1;
        row[4 + j] = weights[i].weight[j];
      }
      for (int r = 0; r < 8; ++r) {
        b(col[r]) += row[r] * samples[i].z;
        for (int c = 0; c < 8; ++c) a(col[r], col[c]) += row[r] * row[c];
      }
    }
    if (n < 4 * k) return {};
    const double per_node = static_cast<double>(n) / k;
    const double smooth = o.smoothness * per_node, pull = o.pull * per_node;
    auto penalise_difference = [&](int i, int j) {
      for (int c = 0; c < 2; ++c) {
        a(2 * i + c, 2 * i + c) += smooth;
        a(2 * j + c, 2 * j + c) += smooth;
        a(2 * i + c, 2 * j + c) -= smooth;
        a(2 * j + c, 2 * i + c) -= smooth;
      }
    };
    for (int y = 0; y < m.nodes_y; ++y)
      for (int x = 0; x < m.nodes_x; ++x) {
        const int i = y * m.nodes_x + x;
        if (x + 1 < m.nodes_x) penalise_difference(i, i + 1);
        if (y + 1 < m.nodes_y) penalise_difference(i, i + m.nodes_x);
        a(2 * i, 2 * i) += pull;
        b(2 * i) += pull * global.scale * p0;
        a(2 * i + 1, 2 * i + 1) += pull;
        b(2 * i + 1) += pull * global.shift;
      }
    sol = a.ldlt().solve(b);
    m.scale.assign(k, 0);
    m.shift.assign(k, 0);
    for (int i = 0; i < k; ++i) {
      m.scale[i] = sol(2 * i) / p0;
      m.shift[i] = sol(2 * i + 1);
    }
    std::vector<double> res(samples.size());
    for (size_t i = 0; i < samples.size(); ++i)
      res[i] = std::abs(m.Apply(samples[i].x, samples[i].y, samples[i].prior) - samples[i].z);
    if (!KeepInliers(res, floor_threshold, &use)) break;
  }
  for (double s : m.scale)
    if (!(s > 0)) return {};
  return m;
}

torch::Tensor AnchoredDepthLoss(const torch::Tensor& depth, const torch::Tensor& target, const torch::Tensor& mask) {
  const torch::Tensor m = mask.to(depth.scalar_type());
  const torch::Tensor n = m.sum();
  if (n.item<double>() == 0) return (depth * 0).sum();
  const torch::Tensor safe = torch::where(mask, target, torch::ones_like(target));
  return (m * (depth - target).abs() / safe).sum() / n;
}

}  // namespace atlasgs
