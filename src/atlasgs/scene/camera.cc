#include "atlasgs/scene/camera.h"

#include <Eigen/Dense>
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

ViewFrustum::ViewFrustum(const Camera& camera, int width, int height) : cam_from_world_(camera.cam_from_world) {
  const Intrinsics& k = camera.intrinsics;
  // x = fx X / Z + cx >= 0  <=>  fx X + cx Z >= 0, and x <= width  <=>  -fx X + (width - cx) Z >= 0 (Z > 0).
  normals_ = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(k.fx, 0, k.cx), Eigen::Vector3d(-k.fx, 0, width - k.cx),
              Eigen::Vector3d(0, k.fy, k.cy), Eigen::Vector3d(0, -k.fy, height - k.cy)};
  for (auto& n : normals_) n.normalize();
}

bool ViewFrustum::SphereOutside(const Eigen::Vector3d& centre_in_world, double radius) const {
  const Eigen::Vector3d c = cam_from_world_ * centre_in_world;
  for (const auto& n : normals_)
    if (n.dot(c) + radius < 0) return true;
  return false;
}

void DecomposeProjectionMatrix(const Eigen::Matrix<double, 3, 4>& projection, Eigen::Matrix3d* K, Rigid3* cam_from_world) {
  Eigen::Matrix<double, 3, 4> P = projection;
  if (P.leftCols<3>().determinant() < 0) P = -P;  // projective scale: make det(KR) > 0
  // RQ decomposition of A = P[:, :3] via QR of the row-reversed transpose.
  const Eigen::Matrix3d A = P.leftCols<3>();
  Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
  J(0, 2) = J(1, 1) = J(2, 0) = 1;
  Eigen::HouseholderQR<Eigen::Matrix3d> qr((J * A).transpose());
  const Eigen::Matrix3d Qp = qr.householderQ();
  const Eigen::Matrix3d Rp = qr.matrixQR().triangularView<Eigen::Upper>();
  Eigen::Matrix3d k = J * Rp.transpose() * J;
  Eigen::Matrix3d r = J * Qp.transpose();
  const Eigen::Matrix3d D = k.diagonal().cwiseSign().asDiagonal();
  k = k * D;
  r = D * r;  // D*D = I keeps k*r = A
  if (r.determinant() < 0) {  // cannot happen with det(A) > 0 and positive diag(k); guard anyway
    r = -r;
    k = -k;
  }
  const Eigen::Vector3d t = k.inverse() * P.col(3);
  *K = k / k(2, 2);
  cam_from_world->rotation = r;
  cam_from_world->translation = t;
}

int DownscaledSize(int size, double factor) {
  return std::max(1, static_cast<int>(std::lround(size / factor)));
}

}  // namespace atlasgs
