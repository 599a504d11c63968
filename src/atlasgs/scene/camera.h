// Pinhole cameras and rigid transforms.
//
// Conventions (used everywhere in atlasgs):
// - Camera frame is OpenCV/COLMAP: x right, y down, z forward. Depth means z in this frame.
// - Poses are named target_from_source: `cam_from_world` maps a point in world coordinates to the
//   camera frame, x_cam = R * x_world + t (COLMAP's qvec/tvec).
// - Pixel coordinates are COLMAP's: the image spans [0, W] x [0, H] and the centre of pixel (i, j)
//   (column i, row j) is at (i + 0.5, j + 0.5). A centred principal point is therefore (W/2, H/2).
//   (The 2DGS reference uses integer pixel centres with cx = (W-1)/2, which is the same geometry.)
// - Any principal point is supported; nothing assumes cx = W/2.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace atlasgs {

struct Rigid3 {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  Rigid3 operator*(const Rigid3& other) const {
    return {rotation * other.rotation, rotation * other.translation + translation};
  }
  Rigid3 Inverse() const { return {rotation.transpose(), -(rotation.transpose() * translation)}; }
  Eigen::Matrix4d Matrix() const;
  static Rigid3 FromMatrix(const Eigen::Matrix4d& m);
  // Unit quaternion in (w, x, y, z) order, COLMAP's qvec.
  Eigen::Vector4d QuaternionWxyz() const;
  static Rigid3 FromQuaternionWxyz(const Eigen::Vector4d& qvec, const Eigen::Vector3d& tvec);
};

struct Intrinsics {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;

  Eigen::Matrix3d K() const;
  // Intrinsics of the same camera imaging at width x height pixels (image resized, not cropped).
  Intrinsics Resized(int new_width, int new_height) const;
  bool IsValid() const { return width > 0 && height > 0 && fx > 0 && fy > 0; }
};

struct Camera {
  Intrinsics intrinsics;
  Rigid3 cam_from_world;

  Eigen::Vector3d Center() const { return cam_from_world.Inverse().translation; }
  // Pixel (x, y) and depth z of a world point; z <= 0 means behind the camera.
  Eigen::Vector3d Project(const Eigen::Vector3d& point_in_world) const;
  // Unit-z ray direction in world coordinates through pixel coordinate (x, y).
  Eigen::Vector3d RayDirectionInWorld(double x, double y) const;
};

// The view frustum of a camera over a [0, width) x [0, height) pixel rectangle, as the half-spaces
// through the camera centre in which a point must lie to be in front (z > 0) and project inside it.
// For culling before projecting many points: a sphere it calls outside holds no point that would
// project inside (exact, not approximate: the test is conservative in the sphere's favour).
class ViewFrustum {
 public:
  ViewFrustum(const Camera& camera, int width, int height);
  bool SphereOutside(const Eigen::Vector3d& centre_in_world, double radius) const;

 private:
  Rigid3 cam_from_world_;
  std::array<Eigen::Vector3d, 5> normals_;  // unit, camera frame
};

// Splits a projection matrix P = K [R | t] (any non-zero scale) into intrinsics K (upper triangular,
// positive diagonal, K(2,2) = 1) and cam_from_world = (R, t), as OpenCV's decomposeProjectionMatrix.
void DecomposeProjectionMatrix(const Eigen::Matrix<double, 3, 4>& projection, Eigen::Matrix3d* K,
                               Rigid3* cam_from_world);

// Integer dimensions after downscaling by `factor` (>= 1), as atlasgs does on load: round(W / f).
int DownscaledSize(int size, double factor);

}  // namespace atlasgs
