#include "atlasgs/model/frustum.h"

#include <cmath>

namespace atlasgs {

torch::Tensor SpheresInFrustum(const torch::Tensor& centers, const torch::Tensor& radii, const Camera& camera,
                               double near_plane, double margin_px) {
  torch::NoGradGuard no_grad;
  const auto& k = camera.intrinsics;
  const Eigen::Matrix3f r = camera.cam_from_world.rotation.cast<float>();
  const Eigen::Vector3f t = camera.cam_from_world.translation.cast<float>();
  // Eigen is column-major: the blob read row-major is R^T.
  const torch::Tensor rot_t = torch::from_blob(const_cast<float*>(r.data()), {3, 3}, torch::kFloat32).clone();
  const torch::Tensor trans = torch::from_blob(const_cast<float*>(t.data()), {3}, torch::kFloat32).clone();
  const torch::Tensor p = torch::matmul(centers.detach().to(torch::kFloat32), rot_t) + trans;  // camera frame
  const torch::Tensor reach = radii.detach().to(torch::kFloat32);
  const torch::Tensor x = p.select(1, 0), y = p.select(1, 1), z = p.select(1, 2);
  torch::Tensor ok = z > (near_plane - reach);
  // Side planes through the camera centre, x >= a z etc.; signed distance (x - a z) / sqrt(1 + a^2).
  const double bounds[4] = {(-k.cx - margin_px) / k.fx, (k.width - k.cx + margin_px) / k.fx,
                            (-k.cy - margin_px) / k.fy, (k.height - k.cy + margin_px) / k.fy};
  const torch::Tensor coords[2] = {x, y};
  for (int axis = 0; axis < 2; ++axis) {
    const double lo = bounds[2 * axis], hi = bounds[2 * axis + 1];
    ok &= (coords[axis] - lo * z) / std::sqrt(1 + lo * lo) >= -reach;
    ok &= (hi * z - coords[axis]) / std::sqrt(1 + hi * hi) >= -reach;
  }
  return ok.nonzero().squeeze(1);
}

}  // namespace atlasgs
