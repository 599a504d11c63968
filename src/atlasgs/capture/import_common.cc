#include "atlasgs/capture/import_common.h"

#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {

std::vector<size_t> ThinEvenly(const std::vector<size_t>& kept, int max_count) {
  if (max_count <= 0 || kept.size() <= static_cast<size_t>(max_count)) return kept;
  const size_t m = static_cast<size_t>(max_count);
  std::vector<size_t> thin;
  for (size_t j = 0; j < m; ++j) thin.push_back(kept[m == 1 ? 0 : j * (kept.size() - 1) / (m - 1)]);
  return thin;
}

std::vector<uint8_t> FaceClassesFromVertices(const std::vector<int>& vertex_classes,
                                             const std::vector<Eigen::Vector3i>& triangles) {
  std::vector<uint8_t> faces(triangles.size());
  for (size_t f = 0; f < triangles.size(); ++f) {
    int votes[4] = {0, 0, 0, 0};
    for (int k = 0; k < 3; ++k) ++votes[vertex_classes.at(triangles[f][k])];
    int best = vertex_classes[triangles[f][0]];
    for (int c = 0; c < 4; ++c)
      if (votes[c] >= 2) best = c;
    faces[f] = static_cast<uint8_t>(best);
  }
  return faces;
}

std::vector<double> WriteGt(const std::filesystem::path& scene, const TriangleMesh& mesh,
                            const std::vector<uint8_t>& face_classes) {
  ATLASGS_CHECK(!mesh.triangles.empty(), "the GT mesh for ", scene.string(), " has no faces");
  CreateFolders(scene / "gt");
  WriteMeshPly(scene / "gt" / "mesh.ply", mesh);
  if (face_classes.empty()) return {};
  ATLASGS_CHECK(face_classes.size() == mesh.triangles.size(), "WriteGt: ", face_classes.size(), " classes for ",
                mesh.triangles.size(), " faces");
  WriteNpy(scene / "gt" / "mesh_labels.npy",
           NpyArray::FromUint8({static_cast<int64_t>(face_classes.size())}, face_classes.data()));
  std::vector<double> shares(4, 0.0);
  for (uint8_t c : face_classes) shares[c] += 1.0 / face_classes.size();
  return shares;
}

}  // namespace atlasgs
