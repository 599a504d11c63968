#include "atlasgs/synth/mesh_io.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "atlasgs/scene/ply_io.h"
#include "atlasgs/synth/texture.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"

namespace atlasgs {

void WriteSynthMeshPly(const std::filesystem::path& path, const SynthScene& scene) {
  TriangleMesh mesh;
  mesh.vertices = scene.vertices;
  mesh.vertex_colors.assign(scene.vertices.size(), Eigen::Vector3d(0.5, 0.5, 0.5));
  for (int f = 0; f < scene.NumFaces(); ++f) {
    const Eigen::Vector3d c = MaterialMeanColor(scene.materials[scene.face_materials[f]]).cwiseMin(1.0).cwiseMax(0.0);
    for (int k = 0; k < 3; ++k) mesh.vertex_colors[scene.triangles[f][k]] = c;
  }
  mesh.triangles = scene.triangles;
  WriteMeshPly(path, mesh);
}

void WritePointsPly(const std::filesystem::path& path, const ColmapModel& model) {
  std::ostringstream header;
  header << "ply\nformat binary_little_endian 1.0\nelement vertex " << model.points3D.size()
         << "\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n"
            "property float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  const std::string hs = header.str();
  std::vector<uint8_t> bytes(hs.begin(), hs.end());
  for (const auto& [id, p] : model.points3D) {
    const float v[6] = {static_cast<float>(p.xyz.x()), static_cast<float>(p.xyz.y()), static_cast<float>(p.xyz.z()),
                        0.f, 0.f, 0.f};
    const size_t at = bytes.size();
    bytes.resize(at + sizeof(v) + 3);
    std::memcpy(bytes.data() + at, v, sizeof(v));
    for (int c = 0; c < 3; ++c) bytes[at + sizeof(v) + c] = p.rgb[c];
  }
  WriteFileBytesAtomic(path, bytes);
}

}  // namespace atlasgs
