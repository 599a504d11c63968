// Test helpers of the capture importers: the exact box room of the sfm tests (sfm/test_room.h, header
// only), its depth, and its mesh with per-vertex labels as the datasets ship scans.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/sfm/test_room.h"
#include "atlasgs/util/npy.h"

namespace atlasgs::capture_testing {
using sfm_testing::kRoomMax;
using sfm_testing::kRoomMin;

// z-depth where the ray through pixel (x, y) leaves the room (unit-z rays: t is the depth).
inline double RoomDepth(const Camera& cam, double x, double y) {
  const Eigen::Vector3d eye = cam.Center(), dir = cam.RayDirectionInWorld(x, y);
  double t = 1e30;
  for (int a = 0; a < 3; ++a)
    if (std::abs(dir[a]) > 1e-12) t = std::min(t, ((dir[a] > 0 ? kRoomMax[a] : kRoomMin[a]) - eye[a]) / dir[a]);
  return t;
}

// The room's six faces as 24 vertices (4 per face, in the order floor, ceiling, -y wall, +y wall, -x
// wall, +x wall) and 12 triangles.
inline void RoomScanGeometry(std::vector<Eigen::Vector3f>* vertices, std::vector<Eigen::Vector3i>* triangles) {
  const Eigen::Vector3d lo = kRoomMin, hi = kRoomMax;
  auto quad = [&](Eigen::Vector3d a, Eigen::Vector3d b, Eigen::Vector3d c, Eigen::Vector3d d) {
    const int base = static_cast<int>(vertices->size());
    for (const auto& p : {a, b, c, d}) vertices->push_back(p.cast<float>());
    triangles->emplace_back(base, base + 1, base + 2);
    triangles->emplace_back(base, base + 2, base + 3);
  };
  quad({lo.x(), lo.y(), lo.z()}, {hi.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), lo.z()}, {lo.x(), hi.y(), lo.z()});
  quad({lo.x(), lo.y(), hi.z()}, {hi.x(), lo.y(), hi.z()}, {hi.x(), hi.y(), hi.z()}, {lo.x(), hi.y(), hi.z()});
  quad({lo.x(), lo.y(), lo.z()}, {hi.x(), lo.y(), lo.z()}, {hi.x(), lo.y(), hi.z()}, {lo.x(), lo.y(), hi.z()});
  quad({lo.x(), hi.y(), lo.z()}, {hi.x(), hi.y(), lo.z()}, {hi.x(), hi.y(), hi.z()}, {lo.x(), hi.y(), hi.z()});
  quad({lo.x(), lo.y(), lo.z()}, {lo.x(), hi.y(), lo.z()}, {lo.x(), hi.y(), hi.z()}, {lo.x(), lo.y(), hi.z()});
  quad({hi.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), lo.z()}, {hi.x(), hi.y(), hi.z()}, {hi.x(), lo.y(), hi.z()});
}

// A binary PLY of the room scan as ScanNet writes *_vh_clean_2(.labels).ply: x y z float, red green
// blue alpha uchar, with `labels` (one per face of RoomScanGeometry) a ushort 'label' per vertex.
inline void WriteRoomScanPly(const std::filesystem::path& path, const std::vector<uint16_t>& labels = {}) {
  std::vector<Eigen::Vector3f> v;
  std::vector<Eigen::Vector3i> t;
  RoomScanGeometry(&v, &t);
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex 24\nproperty float x\nproperty float y\n"
                  "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n";
  if (!labels.empty()) s += "property ushort label\n";
  s += "element face 12\nproperty list uchar int vertex_indices\nend_header\n";
  for (size_t i = 0; i < v.size(); ++i) {
    s.append(reinterpret_cast<const char*>(v[i].data()), 12);
    s.append(4, static_cast<char>(200));
    if (!labels.empty()) s.append(reinterpret_cast<const char*>(&labels[i / 4]), 2);
  }
  for (const Eigen::Vector3i& tri : t) {
    s.push_back(3);
    for (int k = 0; k < 3; ++k) s.append(reinterpret_cast<const char*>(&tri[k]), 4);
  }
  WriteFileBytesAtomic(path, std::vector<uint8_t>(s.begin(), s.end()));
}

}  // namespace atlasgs::capture_testing
