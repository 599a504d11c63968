#include "atlasgs/synth/colmap_sfm.h"

#include <open3d/core/Tensor.h>
#include <open3d/t/geometry/RaycastingScene.h>

// Open3D's Logging.h defines LogInfo/LogWarning/LogDebug as macros; ours are functions.
#undef LogInfo
#undef LogWarning
#undef LogDebug

#include <algorithm>
#include <cmath>

#include "atlasgs/util/log.h"

namespace atlasgs {

void MeasureSfmAgainstSurface(const SynthScene& scene, const ColmapModel& model, SfmStats* stats) {
  namespace core = open3d::core;
  const SfmModelStats m = ComputeSfmModelStats(model);
  stats->points = static_cast<int>(m.num_points);
  stats->mean_track_length = m.mean_track_length;
  stats->images_with_points = m.images_with_points;
  stats->candidates = 0;
  if (model.points3D.empty()) return;
  std::vector<float> v, q;
  std::vector<uint32_t> t;
  for (const auto& p : scene.vertices) v.insert(v.end(), {float(p.x()), float(p.y()), float(p.z())});
  for (const auto& f : scene.triangles) t.insert(t.end(), {uint32_t(f[0]), uint32_t(f[1]), uint32_t(f[2])});
  std::vector<Eigen::Vector3d> points;
  for (const auto& [id, p] : model.points3D) {
    points.push_back(p.xyz);
    q.insert(q.end(), {float(p.xyz.x()), float(p.xyz.y()), float(p.xyz.z())});
  }
  open3d::t::geometry::RaycastingScene rs;
  rs.AddTriangles(core::Tensor(v, {int64_t(scene.vertices.size()), 3}, core::Float32),
                  core::Tensor(t, {int64_t(scene.triangles.size()), 3}, core::UInt32));
  auto res = rs.ComputeClosestPoints(core::Tensor(q, {int64_t(points.size()), 3}, core::Float32));
  const std::vector<float> closest = res["points"].ToFlatVector<float>();
  const std::vector<uint32_t> faces = res["primitive_ids"].ToFlatVector<uint32_t>();
  std::vector<double> d(points.size());
  stats->outliers = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    d[i] = (points[i] - Eigen::Vector3d(closest[3 * i], closest[3 * i + 1], closest[3 * i + 2])).norm();
    const int label = scene.face_labels[faces[i]];
    if (label < 4) {
      ++stats->points_per_label[label];
      if (d[i] < 0.05) ++stats->points_per_label_within_5cm[label];
    }
    stats->outliers += d[i] >= 0.05;
    stats->far_points += d[i] > 1.0;
  }
  std::sort(d.begin(), d.end());
  stats->median_distance_m = d[d.size() / 2];
  stats->p90_distance_m = d[std::min(d.size() - 1, static_cast<size_t>(0.9 * d.size()))];
  stats->max_distance_m = d.back();
}

ColmapModel TriangulateSynthImages(const SynthScene& scene, const std::vector<Camera>& cameras,
                                   const std::vector<std::string>& names, const std::filesystem::path& out_dir,
                                   const ColmapRunOptions& options, SfmStats* stats) {
  const ColmapModel model =
      TriangulateKnownPoses(out_dir / "images", names, cameras, out_dir / "colmap", options,
                            [](const SfmStageProgress& p) {
                              if (p.finished) LogInfo("synth: colmap ", p.stage, " ", p.seconds, " s");
                            });
  MeasureSfmAgainstSurface(scene, model, stats);
  return model;
}

}  // namespace atlasgs
