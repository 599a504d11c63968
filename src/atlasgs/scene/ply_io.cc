#include "atlasgs/scene/ply_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "atlasgs/scene/ply_reader.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"
#include "atlasgs/util/npy.h"  // ReadFileBytes

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

// A binary little-endian PLY written durably: header and records are buffered in memory, written to
// a temporary name and renamed over `path` only when every byte reached the disk (util/file_io.h),
// so that a full disk or an unwritable folder is an error naming the file and never leaves a
// truncated file in place of the previous one. Open3D's writers reported success on a disk that
// took 1 KB of a 300 KB mesh.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "PlyBuffer writes the host's bytes as little-endian");
class PlyBuffer {
 public:
  explicit PlyBuffer(const std::string& header) : bytes_(header.begin(), header.end()) {}
  template <typename T>
  void Put(T v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void Commit(const fs::path& path) const { WriteFileBytesDurable(path, bytes_.data(), bytes_.size()); }
  void Reserve(size_t n) { bytes_.reserve(bytes_.size() + n); }

 private:
  std::vector<uint8_t> bytes_;
};

uint8_t ColorByte(double c) { return static_cast<uint8_t>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0)); }

}  // namespace

PointCloud ReadPointCloudPly(const fs::path& path) {
  ATLASGS_CHECK(fs::exists(path), path.string(), ": file not found");
  const PlyContents ply = ParsePly(ReadFileBytes(path), path.string());
  ATLASGS_CHECK(!ply.vertices.empty(), path.string(), ": point cloud has no points");
  PointCloud out;
  out.xyz = ply.vertices;
  for (size_t i = 0; i < ply.vertices.size(); ++i)
    out.rgb.push_back(ply.colors.empty() ? Eigen::Vector3f(0.5f, 0.5f, 0.5f) : Eigen::Vector3f(ply.colors[i].cast<float>()));
  return out;
}

void WritePointCloudPly(const fs::path& path, const PointCloud& cloud) {
  const bool colors = !cloud.rgb.empty();
  ATLASGS_CHECK(!colors || cloud.rgb.size() == cloud.xyz.size(), path.string(), ": ", cloud.rgb.size(),
                " colours for ", cloud.xyz.size(), " points");
  PlyBuffer ply(StrCat("ply\nformat binary_little_endian 1.0\nelement vertex ", cloud.xyz.size(),
                       "\nproperty double x\nproperty double y\nproperty double z\n",
                       colors ? "property uchar red\nproperty uchar green\nproperty uchar blue\n" : "", "end_header\n"));
  ply.Reserve(cloud.xyz.size() * (24 + 3));
  for (size_t i = 0; i < cloud.xyz.size(); ++i) {
    for (int k = 0; k < 3; ++k) ply.Put(cloud.xyz[i][k]);
    if (colors)
      for (int k = 0; k < 3; ++k) ply.Put(ColorByte(cloud.rgb[i][k]));
  }
  ply.Commit(path);
}

TriangleMesh ReadMeshPly(const fs::path& path) {
  ATLASGS_CHECK(fs::exists(path), path.string(), ": file not found");
  PlyContents ply = ParsePly(ReadFileBytes(path), path.string());
  ATLASGS_CHECK(!ply.triangles.empty(), path.string(), ": mesh has no triangles");
  return {std::move(ply.vertices), std::move(ply.triangles), std::move(ply.colors)};
}

void WriteMeshPly(const fs::path& path, const TriangleMesh& mesh) {
  const bool colors = !mesh.vertex_colors.empty();
  ATLASGS_CHECK(!colors || mesh.vertex_colors.size() == mesh.vertices.size(), path.string(), ": ",
                mesh.vertex_colors.size(), " colours for ", mesh.vertices.size(), " vertices");
  const int64_t n = static_cast<int64_t>(mesh.vertices.size());
  for (const Eigen::Vector3i& t : mesh.triangles)
    ATLASGS_CHECK((t.array() >= 0).all() && (t.cast<int64_t>().array() < n).all(), path.string(),
                  ": a triangle names a vertex beyond the ", n, " vertices");
  PlyBuffer ply(StrCat("ply\nformat binary_little_endian 1.0\nelement vertex ", n,
                       "\nproperty double x\nproperty double y\nproperty double z\n",
                       colors ? "property uchar red\nproperty uchar green\nproperty uchar blue\n" : "",
                       "element face ", mesh.triangles.size(), "\nproperty list uchar int vertex_indices\nend_header\n"));
  ply.Reserve(mesh.vertices.size() * (24 + 3) + mesh.triangles.size() * 13);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) ply.Put(mesh.vertices[i][k]);
    if (colors)
      for (int k = 0; k < 3; ++k) ply.Put(ColorByte(mesh.vertex_colors[i][k]));
  }
  for (const Eigen::Vector3i& t : mesh.triangles) {
    ply.Put(static_cast<uint8_t>(3));
    for (int k = 0; k < 3; ++k) ply.Put(static_cast<int32_t>(t[k]));
  }
  ply.Commit(path);
}

}  // namespace atlasgs
