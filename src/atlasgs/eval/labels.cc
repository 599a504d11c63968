#include "atlasgs/eval/labels.h"

#include <system_error>

#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"

namespace atlasgs {
namespace fs = std::filesystem;
namespace {

std::vector<int> ReadLabelFile(const fs::path& path) {
  const NpyArray a = ReadNpy(path);
  const char kind = a.dtype.empty() ? '?' : a.dtype[0];
  ATLASGS_CHECK(kind == 'u' || kind == 'i', path.string(), ": labels must be integers, got dtype ", a.dtype);
  ATLASGS_CHECK(a.shape.size() == 1, path.string(), ": labels must be 1-D (one per face), got ", a.shape.size(),
                " dimensions");
  std::vector<int> labels;
  labels.reserve(size_t(a.NumElements()));
  for (double v : a.ToDouble()) {
    ATLASGS_CHECK(v >= 0 && v < kNumSemanticClasses, path.string(), ": label ", v,
                  " is not a class (0 wall, 1 floor, 2 ceiling, 3 other)");
    labels.push_back(int(v));
  }
  return labels;
}

}  // namespace

std::vector<int> ReadFaceLabels(const fs::path& path, size_t num_faces, const std::string& gt_name) {
  ATLASGS_CHECK(fs::exists(path), path.string(), ": label file not found");
  std::vector<int> labels = ReadLabelFile(path);
  ATLASGS_CHECK(labels.size() == num_faces, path.string(), ": ", labels.size(), " labels, but the GT mesh ", gt_name,
                " has ", num_faces, " faces (one label per face)");
  return labels;
}

std::vector<int> VertexLabels(const TriangleMesh& mesh, const std::vector<int>& face_labels) {
  ATLASGS_CHECK(face_labels.size() == mesh.triangles.size(), "vertex labels: ", face_labels.size(),
                " face labels for ", mesh.triangles.size(), " faces");
  std::vector<int> labels(mesh.vertices.size(), kNoLabel);
  std::vector<double> best(mesh.vertices.size(), -1.0);
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& f = mesh.triangles[t];
    const double area =
        0.5 * (mesh.vertices[f[1]] - mesh.vertices[f[0]]).cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]).norm();
    for (int k = 0; k < 3; ++k)
      if (area > best[f[k]]) best[f[k]] = area, labels[f[k]] = face_labels[t];
  }
  return labels;
}

GtLabels ResolveGtLabels(const fs::path& explicit_path, const fs::path& scene, const fs::path& gt, size_t num_faces) {
  GtLabels out;
  if (!explicit_path.empty()) {
    out.faces = ReadFaceLabels(explicit_path, num_faces, gt.string());
    out.path = explicit_path;
    out.note = "labels " + explicit_path.string();
    return out;
  }
  if (scene.empty()) return out;
  const fs::path own_gt = scene / "gt" / "mesh.ply", path = scene / "gt" / "mesh_labels.npy";
  std::error_code ec;
  if (!fs::exists(path) || !fs::equivalent(gt, own_gt, ec)) return out;
  try {
    std::vector<int> labels = ReadLabelFile(path);
    if (labels.size() != num_faces) {
      out.note = StrCat("labels ", path.string(), " not used: ", labels.size(), " labels for the GT's ", num_faces,
                        " faces");
      return out;
    }
    out.faces = std::move(labels);
  } catch (const Error& e) {
    out.note = StrCat("labels not used: ", e.what());
    return out;
  }
  out.path = path;
  out.note = "labels " + path.string() + " (the scene's, found automatically)";
  return out;
}

}  // namespace atlasgs
