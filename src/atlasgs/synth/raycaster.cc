#include "atlasgs/synth/raycaster.h"

#include <Eigen/Geometry>
#include <embree3/rtcore.h>

#include <cmath>
#include <limits>

#include "atlasgs/util/error.h"

namespace atlasgs {

RayCaster::RayCaster(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3i>& triangles) {
  ATLASGS_CHECK(!vertices.empty() && !triangles.empty(), "RayCaster: empty mesh");
  vertices_ = vertices;
  triangles_ = triangles;
  RTCDevice device = rtcNewDevice(nullptr);
  ATLASGS_CHECK(device != nullptr, "RayCaster: rtcNewDevice failed (error ", rtcGetDeviceError(nullptr), ")");
  device_ = device;
  RTCScene scene = rtcNewScene(device);
  scene_ = scene;
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertices.size()));
  for (size_t i = 0; i < vertices.size(); ++i)
    for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(vertices[i][k]);
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                             3 * sizeof(unsigned), triangles.size()));
  for (size_t i = 0; i < triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      ATLASGS_CHECK(triangles[i][k] >= 0 && static_cast<size_t>(triangles[i][k]) < vertices.size(),
                    "RayCaster: triangle ", i, " has an out-of-range vertex index");
      idx[3 * i + k] = static_cast<unsigned>(triangles[i][k]);
    }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);
  const RTCError err = rtcGetDeviceError(device);
  ATLASGS_CHECK(err == RTC_ERROR_NONE, "RayCaster: Embree error ", static_cast<int>(err), " building the BVH");
}

RayCaster::~RayCaster() {
  if (scene_) rtcReleaseScene(static_cast<RTCScene>(scene_));
  if (device_) rtcReleaseDevice(static_cast<RTCDevice>(device_));
}

RayHit RayCaster::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_near) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(origin.x());
  rh.ray.org_y = static_cast<float>(origin.y());
  rh.ray.org_z = static_cast<float>(origin.z());
  rh.ray.dir_x = static_cast<float>(direction.x());
  rh.ray.dir_y = static_cast<float>(direction.y());
  rh.ray.dir_z = static_cast<float>(direction.z());
  rh.ray.tnear = static_cast<float>(t_near);
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.flags = 0;
  rh.ray.time = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(static_cast<RTCScene>(scene_), &context, &rh);
  RayHit out;
  if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
    out.face = static_cast<int>(rh.hit.primID);
    out.t = rh.ray.tfar;
    // Refine in double against the plane of the hit face.
    const Eigen::Vector3i& tri = triangles_[out.face];
    const Eigen::Vector3d& a = vertices_[tri[0]];
    const Eigen::Vector3d n = (vertices_[tri[1]] - a).cross(vertices_[tri[2]] - a);
    const double denom = n.dot(direction);
    if (denom != 0) {
      const double t = n.dot(a - origin) / denom;
      if (std::isfinite(t) && t > 0) out.t = t;
    }
  }
  return out;
}

bool RayCaster::Occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  ray.org_x = static_cast<float>(origin.x());
  ray.org_y = static_cast<float>(origin.y());
  ray.org_z = static_cast<float>(origin.z());
  ray.dir_x = static_cast<float>(direction.x());
  ray.dir_y = static_cast<float>(direction.y());
  ray.dir_z = static_cast<float>(direction.z());
  ray.tnear = 0.f;
  ray.tfar = static_cast<float>(t_far);
  ray.mask = 0xFFFFFFFFu;
  ray.flags = 0;
  ray.time = 0;
  rtcOccluded1(static_cast<RTCScene>(scene_), &context, &ray);
  return ray.tfar < 0;  // Embree sets tfar to -inf on a hit
}

}  // namespace atlasgs
