#include "atlasgs/raster/synthetic_surfels.h"

#include <Eigen/Geometry>

#include <cmath>
#include <random>

namespace atlasgs {
namespace {

void SetSoftmaxSemantics(std::mt19937_64& rng, double* out) {
  std::normal_distribution<double> normal(0.0, 1.5);
  double sum = 0;
  for (int k = 0; k < 4; ++k) sum += (out[k] = std::exp(normal(rng)));
  for (int k = 0; k < 4; ++k) out[k] /= sum;
}

}  // namespace

void SurfelSet::Resize(int64_t n) {
  count = n;
  means.assign(3 * n, 0);
  scales.assign(2 * n, 0);
  quats.assign(4 * n, 0);
  opacities.assign(n, 0);
  colors.assign(3 * n, 0);
  semantics.assign(4 * n, 0);
}

SurfelSet RandomSurfels(int64_t n, const Camera& camera, uint64_t seed,
                        const RandomSurfelOptions& options) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  auto uniform = [&](double a, double b) { return a + (b - a) * unit(rng); };
  const Intrinsics& k = camera.intrinsics;
  const Rigid3 world_from_cam = camera.cam_from_world.Inverse();
  SurfelSet set;
  set.Resize(n);
  for (int64_t i = 0; i < n; ++i) {
    const double m = options.frustum_margin;
    const double x = uniform(-m, 1 + m) * k.width, y = uniform(-m, 1 + m) * k.height;
    const double z = uniform(options.min_depth, options.max_depth);
    const Eigen::Vector3d p_cam((x - k.cx) / k.fx * z, (y - k.cy) / k.fy * z, z);
    const Eigen::Vector3d p = world_from_cam * p_cam;
    for (int c = 0; c < 3; ++c) set.means[3 * i + c] = p[c];
    set.scales[2 * i] = uniform(options.min_scale, options.max_scale);
    set.scales[2 * i + 1] = uniform(options.min_scale, options.max_scale);
    Eigen::Vector4d q(normal(rng), normal(rng), normal(rng), normal(rng));
    q *= uniform(0.5, 2.0) / q.norm();
    for (int c = 0; c < 4; ++c) set.quats[4 * i + c] = q[c];
    set.opacities[i] = uniform(options.min_opacity, options.max_opacity);
    for (int c = 0; c < 3; ++c) set.colors[3 * i + c] = unit(rng);
    SetSoftmaxSemantics(rng, &set.semantics[4 * i]);
  }
  return set;
}

Camera RoomCamera(int width, int height) {
  Camera camera;
  // ~70 degrees horizontal field of view, principal point slightly off-centre.
  const double f = 0.5 * width / std::tan(0.5 * 70.0 * M_PI / 180.0);
  camera.intrinsics = {width, height, f, f, 0.5 * width + 0.3, 0.5 * height - 0.2};
  // Camera at (1.5, 1.2, 1.4) in a room [0,6]x[0,4]x[0,3] (z up), looking towards (5, 3.5, 1.0).
  const Eigen::Vector3d center(1.5, 1.2, 1.4), target(5.0, 3.5, 1.0), up(0, 0, 1);
  const Eigen::Vector3d zc = (target - center).normalized();
  const Eigen::Vector3d xc = zc.cross(up).normalized();  // right (y down in the camera)
  const Eigen::Vector3d yc = zc.cross(xc);
  Eigen::Matrix3d world_from_cam_rot;
  world_from_cam_rot << xc, yc, zc;
  camera.cam_from_world = Rigid3{world_from_cam_rot, center}.Inverse();
  return camera;
}

SurfelSet RoomSurfels(int64_t n, const Camera& camera, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Intrinsics& k = camera.intrinsics;
  const Rigid3 world_from_cam = camera.cam_from_world.Inverse();
  const Eigen::Vector3d origin = world_from_cam.translation;
  const Eigen::Vector3d room_min(0, 0, 0), room_max(6, 4, 3);
  SurfelSet set;
  set.Resize(n);
  for (int64_t i = 0; i < n; ++i) {
    // A random pixel's ray hits the room from inside: the nearest exit face.
    const double x = unit(rng) * k.width, y = unit(rng) * k.height;
    const Eigen::Vector3d dir =
        world_from_cam.rotation * Eigen::Vector3d((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0);
    double t_hit = 1e30;
    int axis = 0;
    for (int a = 0; a < 3; ++a) {
      if (dir[a] == 0) continue;
      const double bound = dir[a] > 0 ? room_max[a] : room_min[a];
      const double t = (bound - origin[a]) / dir[a];
      if (t > 0 && t < t_hit) t_hit = t, axis = a;
    }
    const Eigen::Vector3d p = origin + t_hit * dir;  // dir has unit camera z: t_hit is the depth
    for (int c = 0; c < 3; ++c) set.means[3 * i + c] = p[c];
    // Normal along the face axis, slightly jittered; random in-plane rotation.
    Eigen::Vector3d nrm = Eigen::Vector3d::Unit(axis) + 0.05 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    nrm.normalize();
    Eigen::Vector3d tangent = nrm.unitOrthogonal();
    const double angle = 2 * M_PI * unit(rng);
    tangent = Eigen::AngleAxisd(angle, nrm) * tangent;
    Eigen::Matrix3d rot;
    rot << tangent, nrm.cross(tangent), nrm;
    const Eigen::Quaterniond q(rot);
    set.quats[4 * i] = q.w(), set.quats[4 * i + 1] = q.x(), set.quats[4 * i + 2] = q.y(),
                  set.quats[4 * i + 3] = q.z();
    // Footprint sigma of 0.5..2 px at this depth.
    for (int c = 0; c < 2; ++c) set.scales[2 * i + c] = (0.5 + 1.5 * unit(rng)) * t_hit / k.fx;
    set.opacities[i] = 0.2 + 0.75 * unit(rng);
    // A procedural texture (checker per face) for the colours.
    const int checker = (int(std::floor(2 * p[0])) + int(std::floor(2 * p[1])) + int(std::floor(2 * p[2]))) & 1;
    for (int c = 0; c < 3; ++c)
      set.colors[3 * i + c] = 0.25 + 0.5 * checker * (c == axis ? 1.0 : 0.6) + 0.1 * unit(rng);
    const int label = axis == 2 ? (p[2] < 1.5 ? 1 : 2) : 0;  // wall, floor, ceiling
    for (int c = 0; c < 4; ++c) set.semantics[4 * i + c] = c == label ? 0.85 : 0.05;
  }
  return set;
}

template <typename S>
raster_kernels::CameraParams<S> ToCameraParams(const Camera& camera, const double background[3]) {
  raster_kernels::CameraParams<S> p;
  const Intrinsics& k = camera.intrinsics;
  p.width = k.width;
  p.height = k.height;
  p.fx = S(k.fx), p.fy = S(k.fy), p.cx = S(k.cx), p.cy = S(k.cy);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.rotation[3 * r + c] = S(camera.cam_from_world.rotation(r, c));
    p.translation[r] = S(camera.cam_from_world.translation[r]);
    p.background[r] = background ? S(background[r]) : S(0);
  }
  return p;
}

template raster_kernels::CameraParams<float> ToCameraParams<float>(const Camera&, const double*);
template raster_kernels::CameraParams<double> ToCameraParams<double>(const Camera&, const double*);

}  // namespace atlasgs
