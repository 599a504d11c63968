#include "atlasgs/train/sfm_depth.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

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

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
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
  std::vector<char> use(samples.size(), 1);
  double a = 1, b = 0;
  for (int round = 0; round < 9; ++round) {
    if (!FitAffine(samples, use, ridge, &a, &b)) return out;
    std::vector<double> res(samples.size());
    for (size_t i = 0; i < samples.size(); ++i) res[i] = std::abs(a * samples[i].prior + b - samples[i].z);
    std::vector<double> in_res;
    for (size_t i = 0; i < samples.size(); ++i)
      if (use[i]) in_res.push_back(res[i]);
    const double threshold = std::max(3 * 1.4826 * Median(in_res), floor_threshold);
    bool changed = false;
    for (size_t i = 0; i < samples.size(); ++i) {
      const char keep = res[i] <= threshold;
      changed |= keep != use[i];
      use[i] = keep;
    }
    if (!changed) break;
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
  const torch::Tensor prior = frame.depth.contiguous();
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
    samples.push_back({prior_depth, p.z()});
    if (point_ids) point_ids->push_back(static_cast<int>(i));
  }
  return samples;
}

DepthAlignment FitDepthPriorToPoints(const Frame& frame, int frame_index, const PointCloud& points, int min_points) {
  std::vector<int> ids;
  const std::vector<DepthSample> samples = SfmDepthSamples(frame, frame_index, points, &ids);
  if (static_cast<int>(samples.size()) < min_points) {
    DepthAlignment out;
    out.points = static_cast<int>(samples.size());
    return out;
  }
  DepthAlignment out = FitDepthSamples(samples, min_points);
  out.point_ids = std::move(ids);
  return out;
}

torch::Tensor AnchoredDepthLoss(const torch::Tensor& depth, const torch::Tensor& target, const torch::Tensor& mask) {
  const torch::Tensor m = mask.to(depth.scalar_type());
  const torch::Tensor n = m.sum();
  if (n.item<double>() == 0) return (depth * 0).sum();
  const torch::Tensor safe = torch::where(mask, target, torch::ones_like(target));
  return (m * (depth - target).abs() / safe).sum() / n;
}

}  // namespace atlasgs
