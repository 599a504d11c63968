#include "atlasgs/scene/camera.h"

#include <cmath>

namespace atlasgs {

Eigen::Matrix4d Rigid3::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Rigid3 Rigid3::FromMatrix(const Eigen::Matrix4d& m) {
  return {m.topLeftCorner<3, 3>(), m.topRightCorner<3, 1>()};
}

Eigen::Vector4d Rigid3::QuaternionWxyz() const {
  Eigen::Quaterniond q(rotation);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;  // canonical sign, as COLMAP writes it
  return {q.w(), q.x(), q.y(), q.z()};
}

Rigid3 Rigid3::FromQuaternionWxyz(const Eigen::Vector4d& qvec, const Eigen::Vector3d& tvec) {
  Eigen::Quaterniond q(qvec[0], qvec[1], qvec[2], qvec[3]);
  q.normalize();
  return {q.toRotationMatrix(), tvec};
}

Eigen::Matrix3d Intrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

Intrinsics Intrinsics::Resized(int new_width, int new_height) const {
  // With pixel-corner origin (COLMAP convention) resizing is a pure scale of the image plane.
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  return {new_width, new_height, fx * sx, fy * sy, cx * sx, cy * sy};
}

Eigen::Vector3d Camera::Project(const Eigen::Vector3d& point_in_world) const {
  const Eigen::Vector3d p = cam_from_world * point_in_world;
  const auto& k = intrinsics;
  return {k.fx * p.x() / p.z() + k.cx, k.fy * p.y() / p.z() + k.cy, p.z()};
}

Eigen::Vector3d Camera::RayDirectionInWorld(double x, double y) const {
  const auto& k = intrinsics;
  const Eigen::Vector3d d_cam((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0);
  return cam_from_world.rotation.transpose() * d_cam;
}

int DownscaledSize(int size, double factor) {
  return std::max(1, static_cast<int>(std::lround(size / factor)));
}

}  // namespace atlasgs
