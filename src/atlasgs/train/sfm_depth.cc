#include "atlasgs/train/sfm_depth.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace atlasgs {
namespace {

struct Sample {
  double prior, z;
};

bool FitAffine(const std::vector<Sample>& s, const std::vector<char>& use, double* a, double* b) {
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (!use[i]) continue;
    n += 1;
    sx += s[i].prior;
    sy += s[i].z;
    sxx += s[i].prior * s[i].prior;
    sxy += s[i].prior * s[i].z;
  }
  const double det = n * sxx - sx * sx;
  if (n < 2 || std::abs(det) < 1e-12 * std::max(1.0, n * sxx)) return false;
  *a = (n * sxy - sx * sy) / det;
  *b = (sy - *a * sx) / n;
  return true;
}

double Median(std::vector<double> v) {
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

}  // namespace

DepthAlignment FitDepthPriorToPoints(const Frame& frame, int frame_index, const PointCloud& points, int min_points) {
  DepthAlignment out;
  if (!frame.HasDepth() || points.size() == 0) return out;
  const torch::Tensor prior = frame.depth.contiguous();
  const float* d = prior.data_ptr<float>();
  const int w = static_cast<int>(prior.size(1)), h = static_cast<int>(prior.size(0));
  std::vector<Sample> samples;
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
  }
  out.points = static_cast<int>(samples.size());
  if (out.points < min_points) return out;
  std::vector<double> zs;
  for (const auto& s : samples) zs.push_back(s.z);
  const double floor_threshold = 0.005 * Median(zs);
  std::vector<char> use(samples.size(), 1);
  double a = 1, b = 0;
  for (int round = 0; round < 9; ++round) {
    if (!FitAffine(samples, use, &a, &b)) return out;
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
  out.ok = out.inliers >= min_points && a > 0;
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
