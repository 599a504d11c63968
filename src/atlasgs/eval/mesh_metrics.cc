#include "atlasgs/eval/mesh_metrics.h"

#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/PointCloud.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "atlasgs/util/error.h"

namespace atlasgs {

SurfacePoints SampleSurface(const TriangleMesh& mesh, size_t count, uint64_t seed) {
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
}  // namespace

ReconstructionMetrics ComputeMetrics(const SurfacePoints& pred, const SurfacePoints& gt, const MetricOptions& options) {
  options.Validate();
  ATLASGS_CHECK(!pred.points.empty(), "metrics: the prediction has no points (empty after culling?)");
  ATLASGS_CHECK(!gt.points.empty(), "metrics: the ground truth has no points");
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
  return m;
}

}  // namespace atlasgs
