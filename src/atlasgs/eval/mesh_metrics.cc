#include "atlasgs/eval/mesh_metrics.h"

#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/PointCloud.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "atlasgs/util/error.h"

namespace atlasgs {

SurfacePoints SampleSurface(const TriangleMesh& mesh, size_t count, uint64_t seed, std::vector<int>* face_ids) {
  ATLASGS_CHECK(!mesh.triangles.empty(), "cannot sample the surface of a mesh without triangles");
  const size_t nt = mesh.triangles.size();
  std::vector<double> cdf(nt);
  std::vector<Eigen::Vector3d> face_normal(nt);
  double total = 0;
  for (size_t t = 0; t < nt; ++t) {
    const Eigen::Vector3i& f = mesh.triangles[t];
    const Eigen::Vector3d n = (mesh.vertices[f[1]] - mesh.vertices[f[0]]).cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
    const double a = 0.5 * n.norm();
    face_normal[t] = a > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
    total += a;
    cdf[t] = total;
  }
  ATLASGS_CHECK(total > 0, "cannot sample the surface of a mesh with zero area");
  SurfacePoints out;
  out.points.resize(count);
  out.normals.resize(count);
  if (face_ids) face_ids->resize(count);
  // One generator, sequential: the samples depend only on the seed (not on the thread count).
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (size_t i = 0; i < count; ++i) {
    const double r = u01(rng) * total;
    size_t t = std::upper_bound(cdf.begin(), cdf.end(), r) - cdf.begin();
    t = std::min(t, nt - 1);
    while (face_normal[t].isZero() && t + 1 < nt) ++t;  // r landed exactly on a zero-area face
    double a = u01(rng), b = u01(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;  // fold the square onto the triangle: uniform barycentrics
    const Eigen::Vector3i& f = mesh.triangles[t];
    const Eigen::Vector3d& p0 = mesh.vertices[f[0]];
    out.points[i] = p0 + a * (mesh.vertices[f[1]] - p0) + b * (mesh.vertices[f[2]] - p0);
    out.normals[i] = face_normal[t];
    if (face_ids) (*face_ids)[i] = int(t);
  }
  return out;
}

SurfacePoints MeshVertices(const TriangleMesh& mesh) {
  SurfacePoints out;
  out.points = mesh.vertices;
  out.normals.assign(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (const Eigen::Vector3i& f : mesh.triangles) {
    // Cross product = 2 x area x unit normal: area-weighted accumulation.
    const Eigen::Vector3d n = (mesh.vertices[f[1]] - mesh.vertices[f[0]]).cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
    for (int k = 0; k < 3; ++k) out.normals[f[k]] += n;
  }
  for (auto& n : out.normals) {
    const double len = n.norm();
    n = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }
  return out;
}

namespace {
// The majority label of each voxel, in the order of `down` (the points of VoxelDownSample on the same
// input). A second downsampling of the same points visits the voxels in the same order and averages
// the labels one-hot (classes 0-2 in the colour, class 3 and kNoLabel in the normal channels): each
// average is a label's count over the voxel's count, so the comparisons are exact. The points of the
// two calls are compared, so a change of that order in Open3D fails loudly instead of mislabelling.
std::vector<int> VoxelMajorityLabels(const SurfacePoints& points, double voxel_size,
                                     const std::vector<Eigen::Vector3d>& down) {
  static_assert(kNumSemanticClasses == 4, "the one-hot encoding has room for 4 classes and kNoLabel");
  open3d::geometry::PointCloud pc;
  pc.points_ = points.points;
  pc.colors_.resize(points.points.size());
  pc.normals_.resize(points.points.size());
  for (size_t i = 0; i < points.points.size(); ++i) {
    const int l = points.labels[i];
    ATLASGS_CHECK(l == kNoLabel || (l >= 0 && l < kNumSemanticClasses), "voxel downsampling: label ", l,
                  " is not a class");
    pc.colors_[i] = Eigen::Vector3d(l == 0, l == 1, l == 2);
    pc.normals_[i] = Eigen::Vector3d(l == 3, l == kNoLabel, 0);
  }
  const auto shares = pc.VoxelDownSample(voxel_size);
  ATLASGS_CHECK(shares->points_ == down, "voxel downsampling: the labelled pass visited the voxels differently");
  std::vector<int> labels(down.size());
  for (size_t v = 0; v < down.size(); ++v) {
    const Eigen::Vector3d &c = shares->colors_[v], &n = shares->normals_[v];
    const double share[kNumSemanticClasses + 1] = {c[0], c[1], c[2], n[0], n[1]};
    int best = 0;
    for (int k = 1; k <= kNumSemanticClasses; ++k)
      if (share[k] > share[best]) best = k;
    labels[v] = best == kNumSemanticClasses ? kNoLabel : best;
  }
  return labels;
}
}  // namespace

SurfacePoints VoxelDownsample(const SurfacePoints& points, double voxel_size) {
  ATLASGS_CHECK(voxel_size > 0, "voxel downsampling size must be > 0, got ", voxel_size);
  open3d::geometry::PointCloud pc;
  pc.points_ = points.points;
  if (points.HasNormals()) pc.normals_ = points.normals;
  auto down = pc.VoxelDownSample(voxel_size);
  SurfacePoints out;
  out.points = down->points_;
  if (down->HasNormals()) {
    out.normals = down->normals_;
    for (auto& n : out.normals) {
      const double len = n.norm();
      n = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
    }
  }
  if (points.HasLabels()) out.labels = VoxelMajorityLabels(points, voxel_size, out.points);
  return out;
}

void NearestNeighbors(const std::vector<Eigen::Vector3d>& reference, const std::vector<Eigen::Vector3d>& queries,
                      std::vector<double>* distances, std::vector<int>* indices) {
  ATLASGS_CHECK(!reference.empty(), "nearest neighbours: the reference point set is empty");
  open3d::geometry::PointCloud pc;
  pc.points_ = reference;
  const open3d::geometry::KDTreeFlann tree(pc);
  distances->assign(queries.size(), 0.0);
  if (indices) indices->assign(queries.size(), -1);
  const int64_t n = int64_t(queries.size());
#pragma omp parallel
  {
    std::vector<int> idx(1);
    std::vector<double> d2(1);
#pragma omp for schedule(static)
    for (int64_t i = 0; i < n; ++i) {
      tree.SearchKNN(queries[i], 1, idx, d2);
      (*distances)[i] = std::sqrt(d2[0]);
      if (indices) (*indices)[i] = idx[0];
    }
  }
}

void MetricOptions::Validate() const {
  ATLASGS_CHECK(threshold > 0, "metric threshold must be > 0, got ", threshold);
}

namespace {
// Mean of |n_q . n_r(nn)| over queries with a valid normal and a valid neighbour normal.
double NormalAgreement(const SurfacePoints& q, const SurfacePoints& r, const std::vector<int>& nn) {
  double sum = 0;
  size_t count = 0;
  for (size_t i = 0; i < nn.size(); ++i) {
    const Eigen::Vector3d& a = q.normals[i];
    const Eigen::Vector3d& b = r.normals[nn[i]];
    if (a.isZero() || b.isZero()) continue;
    sum += std::abs(a.dot(b));
    ++count;
  }
  return count ? sum / count : 0.0;
}

// Per-class metrics from the two nearest-neighbour queries of ComputeMetrics: a predicted point's
// class is that of its nearest GT point.
std::vector<ClassMetrics> PerClassMetrics(const std::vector<double>& d_pred, const std::vector<int>& nn_pred,
                                          const std::vector<double>& d_gt, const std::vector<int>& gt_labels,
                                          double threshold) {
  std::vector<ClassMetrics> out(kNumSemanticClasses);
  std::vector<double> acc(kNumSemanticClasses, 0.0), comp(kNumSemanticClasses, 0.0);
  std::vector<size_t> close_pred(kNumSemanticClasses, 0), close_gt(kNumSemanticClasses, 0);
  for (int l : gt_labels)
    ATLASGS_CHECK(l == kNoLabel || (l >= 0 && l < kNumSemanticClasses), "metrics: GT label ", l, " is not a class");
  for (size_t i = 0; i < d_pred.size(); ++i) {
    const int l = gt_labels[nn_pred[i]];
    if (l == kNoLabel) continue;
    ++out[l].num_pred;
    acc[l] += d_pred[i];
    close_pred[l] += d_pred[i] < threshold;
  }
  for (size_t j = 0; j < d_gt.size(); ++j) {
    const int l = gt_labels[j];
    if (l == kNoLabel) continue;
    ++out[l].num_gt;
    comp[l] += d_gt[j];
    close_gt[l] += d_gt[j] < threshold;
  }
  for (int c = 0; c < kNumSemanticClasses; ++c) {
    ClassMetrics& m = out[c];
    if (m.num_gt == 0) continue;  // n/a throughout (a predicted point's class is a GT point's)
    m.recall = double(close_gt[c]) / m.num_gt;
    m.completeness = comp[c] / m.num_gt;
    if (m.num_pred > 0) {
      m.precision = double(close_pred[c]) / m.num_pred;
      m.accuracy = acc[c] / m.num_pred;
    }
    const double p = m.precision.value_or(0.0), r = *m.recall;
    m.fscore = p + r > 0 ? 2 * p * r / (p + r) : 0.0;
  }
  return out;
}
}  // namespace

ReconstructionMetrics ComputeMetrics(const SurfacePoints& pred, const SurfacePoints& gt, const MetricOptions& options) {
  options.Validate();
  ATLASGS_CHECK(!pred.points.empty(), "metrics: the prediction has no points (empty after culling?)");
  ATLASGS_CHECK(!gt.points.empty(), "metrics: the ground truth has no points");
  ATLASGS_CHECK(gt.labels.empty() || gt.HasLabels(), "metrics: ", gt.labels.size(), " labels for ", gt.points.size(),
                " GT points");
  std::vector<double> d_pred, d_gt;
  std::vector<int> nn_pred, nn_gt;
  NearestNeighbors(gt.points, pred.points, &d_pred, &nn_pred);
  NearestNeighbors(pred.points, gt.points, &d_gt, &nn_gt);
  ReconstructionMetrics m;
  m.threshold = options.threshold;
  m.num_pred = pred.points.size();
  m.num_gt = gt.points.size();
  size_t close_pred = 0, close_gt = 0;
  for (double d : d_pred) m.accuracy += d, close_pred += d < options.threshold;
  for (double d : d_gt) m.completeness += d, close_gt += d < options.threshold;
  m.accuracy /= d_pred.size();
  m.completeness /= d_gt.size();
  m.chamfer = 0.5 * (m.accuracy + m.completeness);
  m.precision = double(close_pred) / d_pred.size();
  m.recall = double(close_gt) / d_gt.size();
  m.fscore = m.precision + m.recall > 0 ? 2 * m.precision * m.recall / (m.precision + m.recall) : 0.0;
  if (pred.HasNormals() && gt.HasNormals()) {
    m.has_normal_consistency = true;
    m.nc_accuracy = NormalAgreement(pred, gt, nn_pred);
    m.nc_completeness = NormalAgreement(gt, pred, nn_gt);
    m.normal_consistency = 0.5 * (m.nc_accuracy + m.nc_completeness);
  }
  if (gt.HasLabels()) m.per_class = PerClassMetrics(d_pred, nn_pred, d_gt, gt.labels, options.threshold);
  return m;
}

}  // namespace atlasgs
