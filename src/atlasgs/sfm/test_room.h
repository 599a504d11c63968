// A procedural room for the sfm tests, rendered by an exact box ray caster: the synth module sits
// above sfm and cannot be linked, and a box gives the exact surface distance.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/look_at.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"

namespace atlasgs::sfm_testing {
namespace fs = std::filesystem;

// The room: an axis-aligned box, z up.
inline const Eigen::Vector3d kRoomMin(-2.0, -1.5, 0.0);
inline const Eigen::Vector3d kRoomMax(2.0, 1.5, 2.5);

// Distance of a point to the room's surface (the box boundary), inside or outside.
inline double DistanceToRoom(const Eigen::Vector3d& p) {
  const Eigen::Vector3d centre = 0.5 * (kRoomMin + kRoomMax), half = 0.5 * (kRoomMax - kRoomMin);
  const Eigen::Vector3d q = (p - centre).cwiseAbs() - half;
  return std::abs(q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0));
}

inline double Hash(int64_t x, int64_t y, int64_t seed) {
  uint64_t h = static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull ^ static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4Full ^
               static_cast<uint64_t>(seed) * 0x165667B19E3779F9ull;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return static_cast<double>(h >> 11) / static_cast<double>(1ull << 53);
}

// Smooth value noise in [0, 1] on a lattice of cell size 1.
inline double ValueNoise(double u, double v, int64_t seed) {
  const double fu = std::floor(u), fv = std::floor(v);
  const int64_t iu = static_cast<int64_t>(fu), iv = static_cast<int64_t>(fv);
  auto smooth = [](double t) { return t * t * (3 - 2 * t); };
  const double su = smooth(u - fu), sv = smooth(v - fv);
  const double a = Hash(iu, iv, seed), b = Hash(iu + 1, iv, seed), c = Hash(iu, iv + 1, seed),
               d = Hash(iu + 1, iv + 1, seed);
  return (a * (1 - su) + b * su) * (1 - sv) + (c * (1 - su) + d * su) * sv;
}

// Grey level of face `face` at its 2D coordinates (u, v) in metres: multi-scale blobs that SIFT finds.
inline double Albedo(int face, double u, double v) {
  double n = 0;
  double weight = 0.5;
  for (double cell : {0.35, 0.14, 0.06}) {
    n += weight * ValueNoise(u / cell, v / cell, 7 * face + static_cast<int64_t>(cell * 100));
    weight *= 0.6;
  }
  n /= 0.5 + 0.3 + 0.18;
  return std::clamp(0.5 + 2.0 * (n - 0.5), 0.0, 1.0);
}

// Colour where the ray from `eye` (inside the room) along `dir` leaves the box.
inline Eigen::Vector3d Shade(const Eigen::Vector3d& eye, const Eigen::Vector3d& dir) {
  double t_exit = 1e30;
  int axis = 0;
  bool at_max = false;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12) continue;
    const double bound = dir[a] > 0 ? kRoomMax[a] : kRoomMin[a];
    const double t = (bound - eye[a]) / dir[a];
    if (t < t_exit) t_exit = t, axis = a, at_max = dir[a] > 0;
  }
  const Eigen::Vector3d p = eye + t_exit * dir;
  const int face = 2 * axis + (at_max ? 1 : 0);
  const double g = Albedo(face, p[(axis + 1) % 3], p[(axis + 2) % 3]);
  // A tint per face so that the faces differ in colour too.
  const Eigen::Vector3d tint(0.8 + 0.04 * face, 0.9, 1.0 - 0.04 * face);
  return g * tint;
}

// The room's cameras: z up.
inline Camera LookAt(const Intrinsics& k, const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  return atlasgs::LookAt(eye, target, Eigen::Vector3d::UnitZ(), k);
}

// 3 x 3 rays per pixel (COLMAP pixel convention: pixel (i, j) spans [i, i+1] x [j, j+1]).
inline ImageU8 Render(const Camera& camera) {
  const Intrinsics& k = camera.intrinsics;
  ImageU8 image{k.width, k.height, 3, std::vector<uint8_t>(static_cast<size_t>(k.width) * k.height * 3)};
  const Eigen::Vector3d eye = camera.Center();
  for (int y = 0; y < k.height; ++y) {
    for (int x = 0; x < k.width; ++x) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int sy = 0; sy < 3; ++sy)
        for (int sx = 0; sx < 3; ++sx)
          sum += Shade(eye, camera.RayDirectionInWorld(x + (sx + 0.5) / 3, y + (sy + 0.5) / 3));
      for (int c = 0; c < 3; ++c)
        image.at(x, y, c) = static_cast<uint8_t>(std::lround(std::clamp(sum[c] / 9, 0.0, 1.0) * 255));
    }
  }
  return image;
}

struct TestScene {
  std::vector<std::string> names;
  std::vector<Camera> cameras;
};

// `n` views from an ellipse inside the room, looking across it, alternately up, level and down.
// With two_cameras, odd views use a second camera (other focal length and principal point).
inline TestScene WriteRoomImages(const fs::path& image_dir, int n, bool two_cameras = true) {
  const Intrinsics even{256, 192, 180, 180, 128, 96};
  const Intrinsics odd{256, 192, 195, 193, 124.5, 99.25};
  fs::create_directories(image_dir);
  TestScene scene;
  for (int v = 0; v < n; ++v) {
    const double a = 2 * M_PI * v / n;
    const Eigen::Vector3d eye(1.2 * std::cos(a), 0.8 * std::sin(a), 1.2 + 0.2 * std::sin(2 * a));
    const Eigen::Vector3d target(-1.0 * std::cos(a + 0.4), -0.7 * std::sin(a + 0.4), 1.25 + 0.7 * (v % 3 - 1));
    scene.cameras.push_back(LookAt(two_cameras && v % 2 ? odd : even, eye, target));
    scene.names.push_back(StrCat("view_", v < 10 ? "0" : "", v, ".png"));
    WritePng(image_dir / scene.names.back(), Render(scene.cameras.back()));
  }
  return scene;
}

}  // namespace atlasgs::sfm_testing
