#include "atlasgs/scene/look_at.h"

#include <Eigen/Geometry>

namespace atlasgs {

Camera LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up,
              const Intrinsics& k) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-6) x = z.unitOrthogonal();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Camera cam;
  cam.intrinsics = k;
  cam.cam_from_world.rotation.row(0) = x;
  cam.cam_from_world.rotation.row(1) = y;
  cam.cam_from_world.rotation.row(2) = z;
  cam.cam_from_world.translation = -(cam.cam_from_world.rotation * eye);
  return cam;
}

}  // namespace atlasgs
