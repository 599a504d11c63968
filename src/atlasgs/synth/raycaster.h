// Exact ray casting against a triangle mesh with Embree 3 (BVH, robust mode). Thread-safe queries.
// Embree finds the face in single precision; t is then recomputed in double against that face's plane,
// so hit points lie on the (double) mesh to ~1e-12 m.
#pragma once

#include <Eigen/Core>

#include <vector>

namespace atlasgs {

struct RayHit {
  int face = -1;  // -1: nothing hit
  double t = 0;   // ray parameter: hit = origin + t * direction (direction need not be unit)
  bool Hit() const { return face >= 0; }
};

class RayCaster {
 public:
  RayCaster(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3i>& triangles);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  RayHit Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_near = 0) const;
  // Whether anything lies on origin + t * direction for t in (0, t_far) (Embree occlusion query).
  bool Occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_far) const;

 private:
  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Eigen::Vector3i> triangles_;
  void* device_ = nullptr;  // RTCDevice
  void* scene_ = nullptr;   // RTCScene
};

}  // namespace atlasgs
