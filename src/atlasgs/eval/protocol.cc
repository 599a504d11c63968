#include "atlasgs/eval/protocol.h"

#include <chrono>
#include <cstdio>
#include <sstream>

#include "atlasgs/eval/culling.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"

namespace atlasgs {

void ProtocolSpec::Validate() const {
  ATLASGS_CHECK(obb_crop_scale >= 0, "protocol ", name, ": OBB crop scale must be >= 0");
  ATLASGS_CHECK(downsample_voxel >= 0, "protocol ", name, ": downsample voxel must be >= 0");
  if (refuse_cull) refuse.Validate();
  if (gt_visible_cull) visibility.Validate();
  metrics.Validate();
}

std::vector<std::string> ProtocolNames() { return {"replica", "scannet", "scannetpp", "matrixcity", "street"}; }

ProtocolSpec GetProtocol(const std::string& name) {
  ProtocolSpec p;
  p.name = name;
  p.refuse = RefuseTsdfOptions();
  if (name == "replica") {
    p.obb_crop_scale = 1.05;
    p.surface_samples = 200000;
  } else if (name == "scannet" || name == "scannetpp") {
    p.refuse_cull = true;
    p.downsample_voxel = 0.02;
  } else if (name == "matrixcity") {
    p.downsample_voxel = 0.02;
  } else if (name == "street") {
    p.gt_visible_cull = true;
    p.surface_samples = 200000;
  } else {
    ATLASGS_CHECK(false, "unknown evaluation protocol '", name, "' (replica, scannet, scannetpp, matrixcity, street)");
  }
  return p;
}

namespace {
// The points of a protocol on `mesh`, labelled when `face_labels` has one class per face.
SurfacePoints ToPoints(const TriangleMesh& mesh, const ProtocolSpec& p, uint64_t seed,
                       const std::vector<int>& face_labels = {}) {
  SurfacePoints pts;
  if (p.surface_samples > 0) {
    std::vector<int> faces;
    pts = SampleSurface(mesh, p.surface_samples, seed, face_labels.empty() ? nullptr : &faces);
    for (int f : faces) pts.labels.push_back(face_labels[f]);
  } else {
    pts = MeshVertices(mesh);
    if (!face_labels.empty()) pts.labels = VertexLabels(mesh, face_labels);
  }
  if (p.downsample_voxel > 0) pts = VoxelDownsample(pts, p.downsample_voxel);
  return pts;
}
}  // namespace

EvalReport EvaluateMesh(const TriangleMesh& pred, const TriangleMesh& gt, const ProtocolSpec& protocol,
                        const std::vector<Camera>& cameras, const std::function<void(int, int)>& progress,
                        const std::vector<int>& gt_face_labels) {
  protocol.Validate();
  const auto t0 = std::chrono::steady_clock::now();
  ATLASGS_CHECK(!pred.triangles.empty(), "the predicted mesh has no triangles");
  ATLASGS_CHECK(!gt.triangles.empty(), "the GT mesh has no triangles");
  ATLASGS_CHECK(gt_face_labels.empty() || gt_face_labels.size() == gt.triangles.size(), "evaluation: ",
                gt_face_labels.size(), " GT face labels for ", gt.triangles.size(), " GT faces");
  EvalReport r;
  r.protocol = protocol;
  r.pred_vertices = pred.vertices.size();
  r.pred_triangles = pred.triangles.size();
  r.gt_vertices = gt.vertices.size();
  r.gt_triangles = gt.triangles.size();
  TriangleMesh culled = pred;
  if (protocol.obb_crop_scale > 0) culled = CropToOrientedBox(culled, gt, protocol.obb_crop_scale);
  ATLASGS_CHECK(!(protocol.frustum_cull || protocol.refuse_cull || protocol.gt_visible_cull) || !cameras.empty(),
                "protocol ", protocol.name, " culls with the scene's training poses: pass --scene <dataset>");
  if (protocol.frustum_cull) {
    culled = FrustumCull(culled, cameras);
    r.cull_cameras = int(cameras.size());
  }
  if (protocol.refuse_cull) {
    culled = RefuseCull(culled, cameras, protocol.refuse, progress);
    r.cull_cameras = int(cameras.size());
  }
  r.culled_vertices = culled.vertices.size();
  r.culled_triangles = culled.triangles.size();
  ATLASGS_CHECK(!culled.triangles.empty(), "protocol ", protocol.name,
                ": nothing of the prediction is left after culling (is it in the GT's frame?)");
  TriangleMesh gt_eval;
  std::vector<int> labels_eval;
  if (protocol.gt_visible_cull) {
    std::vector<int> parents;
    gt_eval = CullToVisible(gt, cameras, protocol.visibility, {}, gt_face_labels.empty() ? nullptr : &parents);
    for (int f : parents) labels_eval.push_back(gt_face_labels[f]);
    r.cull_cameras = int(cameras.size());
    r.gt_visible_triangles = gt_eval.triangles.size();
    ATLASGS_CHECK(!gt_eval.triangles.empty(), "protocol ", protocol.name,
                  ": no camera sees any of the GT within ", protocol.visibility.depth_cut, " m");
  }
  const TriangleMesh& gt_used = protocol.gt_visible_cull ? gt_eval : gt;
  const std::vector<int>& labels_used = protocol.gt_visible_cull ? labels_eval : gt_face_labels;
  if (protocol.surface_samples == 0) {
    // Vertex-based protocols assume dense meshes (scanned GT, marching cubes); a coarse GT (e.g. a
    // synthetic mesh of large triangles) makes them meaningless.
    double edge = 0;
    for (const auto& f : gt_used.triangles) edge += (gt_used.vertices[f[0]] - gt_used.vertices[f[1]]).norm();
    edge /= gt_used.triangles.size();
    if (edge > protocol.metrics.threshold)
      LogWarning("protocol ", protocol.name, " uses mesh vertices, but the GT's mean edge is ", edge,
                 " m: its vertices do not sample the surface; use surface samples (--samples 200000)");
  }
  const SurfacePoints pp = ToPoints(culled, protocol, protocol.seed);
  const SurfacePoints gp = ToPoints(gt_used, protocol, protocol.seed + 1, labels_used);
  r.metrics = ComputeMetrics(pp, gp, protocol.metrics);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

namespace {
nlohmann::json OrNull(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); }
}  // namespace

nlohmann::json ToJson(const EvalReport& r) {
  const ReconstructionMetrics& m = r.metrics;
  nlohmann::json j = {
      {"protocol", r.protocol.name},
      {"threshold", m.threshold},
      {"accuracy", m.accuracy},
      {"completeness", m.completeness},
      {"chamfer", m.chamfer},
      {"precision", m.precision},
      {"recall", m.recall},
      {"fscore", m.fscore},
      {"num_pred_points", m.num_pred},
      {"num_gt_points", m.num_gt},
      {"pred_vertices", r.pred_vertices},
      {"pred_triangles", r.pred_triangles},
      {"culled_vertices", r.culled_vertices},
      {"culled_triangles", r.culled_triangles},
      {"gt_vertices", r.gt_vertices},
      {"gt_triangles", r.gt_triangles},
      {"settings",
       {{"obb_crop_scale", r.protocol.obb_crop_scale},
        {"frustum_cull", r.protocol.frustum_cull},
        {"refuse_cull", r.protocol.refuse_cull},
        {"cull_cameras", r.cull_cameras},
        {"refuse_voxel", r.protocol.refuse.voxel_size},
        {"refuse_sdf_trunc", r.protocol.refuse.Truncation()},
        {"refuse_depth_cut", r.protocol.refuse.depth_cut},
        {"gt_visible_cull", r.protocol.gt_visible_cull},
        {"gt_visible_triangles", r.gt_visible_triangles},
        {"visible_depth_cut", r.protocol.visibility.depth_cut},
        {"visible_max_edge", r.protocol.visibility.max_edge},
        {"surface_samples", r.protocol.surface_samples},
        {"downsample_voxel", r.protocol.downsample_voxel},
        {"seed", r.protocol.seed}}},
      {"seconds", r.seconds}};
  if (m.has_normal_consistency) {
    j["nc_accuracy"] = m.nc_accuracy;
    j["nc_completeness"] = m.nc_completeness;
    j["normal_consistency"] = m.normal_consistency;
  } else {
    j["normal_consistency"] = nullptr;
  }
  if (!m.per_class.empty()) {
    nlohmann::json& pc = j["per_class"];
    for (int c = 0; c < kNumSemanticClasses; ++c) {
      const ClassMetrics& cm = m.per_class[c];
      pc[kSemanticClassNames[c]] = {{"precision", OrNull(cm.precision)},   {"recall", OrNull(cm.recall)},
                                    {"fscore", OrNull(cm.fscore)},         {"accuracy", OrNull(cm.accuracy)},
                                    {"completeness", OrNull(cm.completeness)}, {"num_pred", cm.num_pred},
                                    {"num_gt", cm.num_gt}};
    }
  }
  return j;
}

std::string FormatTable(const EvalReport& r) {
  const ReconstructionMetrics& m = r.metrics;
  char buf[512];
  std::ostringstream s;
  std::snprintf(buf, sizeof buf, "protocol %s, threshold %.1f cm, %zu predicted / %zu GT points\n",
                r.protocol.name.c_str(), 100 * m.threshold, m.num_pred, m.num_gt);
  s << buf;
  s << "  Acc[cm]  Comp[cm]  Chamfer[cm]  Prec[%]  Recall[%]  F-score[%]  NC[%]\n";
  char nc[32] = "      -";
  if (m.has_normal_consistency) std::snprintf(nc, sizeof nc, "%7.2f", 100 * m.normal_consistency);
  std::snprintf(buf, sizeof buf, "  %7.3f  %8.3f  %11.3f  %7.2f  %9.2f  %10.2f  %s\n", 100 * m.accuracy,
                100 * m.completeness, 100 * m.chamfer, 100 * m.precision, 100 * m.recall, 100 * m.fscore, nc);
  s << buf;
  if (m.per_class.empty()) return s.str();
  // Units in the title, not in the column names: `./run demo` greps the totals' header "Acc[cm]".
  s << "per class, cm and % (GT face labels; a predicted point has the class of its nearest GT point):\n";
  std::snprintf(buf, sizeof buf, "  %-7s  %7s  %8s  %7s  %9s  %10s  %8s  %8s\n", "class", "Acc", "Comp", "Prec",
                "Recall", "F-score", "pred pts", "GT pts");
  s << buf;
  auto cell = [](const std::optional<double>& v, double scale, int width, int digits) {
    char b[32];
    if (v) std::snprintf(b, sizeof b, "%*.*f", width, digits, scale * *v);
    else std::snprintf(b, sizeof b, "%*s", width, "n/a");
    return std::string(b);
  };
  for (int c = 0; c < kNumSemanticClasses; ++c) {
    const ClassMetrics& cm = m.per_class[c];
    std::snprintf(buf, sizeof buf, "  %-7s  %s  %s  %s  %s  %s  %8zu  %8zu\n", kSemanticClassNames[c],
                  cell(cm.accuracy, 100, 7, 3).c_str(), cell(cm.completeness, 100, 8, 3).c_str(),
                  cell(cm.precision, 100, 7, 2).c_str(), cell(cm.recall, 100, 9, 2).c_str(),
                  cell(cm.fscore, 100, 10, 2).c_str(), cm.num_pred, cm.num_gt);
    s << buf;
  }
  return s.str();
}

}  // namespace atlasgs
