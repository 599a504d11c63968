#include "atlasgs/model/frustum.h"

#include <cmath>
#include <vector>

namespace atlasgs {

torch::Tensor SpheresInFrustum(const torch::Tensor& centers, const torch::Tensor& radii, const Camera& camera,
                               double near_plane, double margin_px) {
  torch::NoGradGuard no_grad;
  const torch::Tensor c = centers.detach().to(torch::kFloat32).contiguous();
  const torch::Tensor rad = radii.detach().to(torch::kFloat32).contiguous();
  const int64_t n = c.size(0);
  const auto& k = camera.intrinsics;
  const Eigen::Matrix3f r = camera.cam_from_world.rotation.cast<float>();
  const Eigen::Vector3f t = camera.cam_from_world.translation.cast<float>();
  // Side planes through the camera centre, x >= a z etc.; signed distance (x - a z) / sqrt(1 + a^2).
  const float bounds[4] = {float((-k.cx - margin_px) / k.fx), float((k.width - k.cx + margin_px) / k.fx),
                           float((-k.cy - margin_px) / k.fy), float((k.height - k.cy + margin_px) / k.fy)};
  float norm[4];
  for (int b = 0; b < 4; ++b) norm[b] = 1.0f / std::sqrt(1.0f + bounds[b] * bounds[b]);
  const float near = float(near_plane);
  const float* cp = c.data_ptr<float>();
  const float* rp = rad.data_ptr<float>();
  // One pass over the spheres (this runs for every training view over every anchor).
  std::vector<uint8_t> inside(n);
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    const Eigen::Vector3f p = r * Eigen::Map<const Eigen::Vector3f>(cp + 3 * i) + t;  // camera frame
    const float reach = rp[i];
    bool ok = p.z() > near - reach;
    for (int axis = 0; axis < 2; ++axis) {
      const float lo = bounds[2 * axis], hi = bounds[2 * axis + 1];
      ok = ok && (p[axis] - lo * p.z()) * norm[2 * axis] >= -reach;
      ok = ok && (hi * p.z() - p[axis]) * norm[2 * axis + 1] >= -reach;
    }
    inside[i] = ok;
  }
  std::vector<int64_t> ids;
  for (int64_t i = 0; i < n; ++i)
    if (inside[i]) ids.push_back(i);
  return torch::tensor(ids, torch::kInt64);
}

}  // namespace atlasgs
