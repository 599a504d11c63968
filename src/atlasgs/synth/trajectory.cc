#include "atlasgs/synth/trajectory.h"

#include <Eigen/Geometry>

#include <cmath>

#include "atlasgs/synth/noise.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

// cam_from_local of a camera at `centre` looking along yaw/pitch (z up) with a roll about the axis.
Rigid3 LookCamera(const Vec3& centre, double yaw, double pitch, double roll) {
  const Vec3 forward(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
  const Vec3 right0 = forward.cross(Vec3(0, 0, 1)).normalized();
  const Vec3 down0 = forward.cross(right0);
  const Vec3 right = std::cos(roll) * right0 + std::sin(roll) * down0;
  const Vec3 down = forward.cross(right);
  Eigen::Matrix3d local_from_cam;
  local_from_cam.col(0) = right;
  local_from_cam.col(1) = down;
  local_from_cam.col(2) = forward;
  Rigid3 cam_from_local;
  cam_from_local.rotation = local_from_cam.transpose();
  cam_from_local.translation = -(cam_from_local.rotation * centre);
  return cam_from_local;
}

// Distance from `origin` (inside) to the boundary of a convex polygon along unit `dir`.
double RayToPolygon(const std::vector<Vec2>& poly, const Vec2& origin, const Vec2& dir) {
  double best = 1e30;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2 p = poly[i], e = poly[(i + 1) % poly.size()] - p;
    const double den = dir.x() * e.y() - dir.y() * e.x();
    if (std::abs(den) < 1e-12) continue;
    const Vec2 w = p - origin;
    const double t = (w.x() * e.y() - w.y() * e.x()) / den;
    const double s = (w.x() * dir.y() - w.y() * dir.x()) / den;
    if (t > 0 && s >= -1e-9 && s <= 1 + 1e-9) best = std::min(best, t);
  }
  return best;
}

bool NearSolid(const SynthScene& scene, const Vec3& p, double margin) {
  for (const SolidBox& b : scene.solids) {
    SolidBox grown = b;
    grown.hx += margin;
    grown.hy += margin;
    grown.z0 -= margin;
    grown.z1 += margin;
    if (grown.Contains(p)) return true;
  }
  return false;
}

// The handheld room trajectory (trajectory.h).
Rigid3 HandheldRoomCamera(const SynthScene& scene, const Vec2& centroid, int i, int n, uint64_t seed) {
  double ph[6];
  for (int k = 0; k < 6; ++k) ph[k] = 2 * kPi * synth_noise::Unit(synth_noise::Hash(seed, 900, k));
  const double s = static_cast<double>(i) / n;
  const double phi = 2 * kPi * s + 0.3;
  const Vec2 dir(std::cos(phi), std::sin(phi));
  const double rb = RayToPolygon(scene.floor_polygon, centroid, dir);
  ATLASGS_CHECK(rb < 1e29, "synth: trajectory origin outside the floor plan");
  const double z = 1.45 + 0.2 * std::sin(2 * kPi * 2 * s + ph[0]);
  double r = std::min((0.55 + 0.2 * std::sin(2 * kPi * 3 * s + ph[1])) * rb, rb - 0.8);
  // Step back towards the centre until the camera stands clear of the furniture.
  while (r > 0 && NearSolid(scene, Vec3(centroid.x() + r * dir.x(), centroid.y() + r * dir.y(), z), 0.35)) r -= 0.05;
  r = std::max(r, 0.0);
  const Vec2 p = centroid + r * dir;
  // w = 1: looking across the room; w = 0: facing the wall behind the camera's own side.
  const double w = 0.5 + 0.5 * std::sin(2 * kPi * 4 * s + ph[2]);
  const double yaw = phi + kPi * w + 0.3 * std::sin(2 * kPi * 7 * s + ph[3]);
  const double burst = std::pow(std::max(0.0, std::sin(2 * kPi * 3 * s + ph[4])), 2);
  const double pitch = -0.2 + 0.45 * std::sin(2 * kPi * 5 * s + ph[5]) + 0.8 * burst;
  const double roll = 0.05 * std::sin(2 * kPi * 6 * s);
  return LookCamera(Vec3(p.x(), p.y(), z), yaw, std::min(pitch, 0.96), roll);
}

}  // namespace

Intrinsics SynthIntrinsics(const SynthOptions& options) {
  Intrinsics k;
  k.width = options.width;
  k.height = options.height;
  k.fx = k.fy = options.width / (2.0 * std::tan(0.5 * options.horizontal_fov_deg * kPi / 180.0));
  k.cx = options.width / 2.0;
  k.cy = options.height / 2.0;
  return k;
}

std::vector<Camera> SynthTrajectory(const SynthScene& scene, const SynthOptions& options) {
  const Intrinsics k = SynthIntrinsics(options);
  const Rigid3 local_from_world = scene.world_from_local.Inverse();
  const int n = options.num_views;
  std::vector<Camera> cameras;
  Vec2 centroid = Vec2::Zero();
  for (const Vec2& p : scene.floor_polygon) centroid += p / static_cast<double>(scene.floor_polygon.size());
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / n;
    const double phi = 2 * kPi * s + 0.3;
    const Vec2 dir(std::cos(phi), std::sin(phi));
    Rigid3 cam_from_local;
    if (scene.type == SynthSceneType::kRoom && options.trajectory == TrajectoryKind::kHandheld) {
      cam_from_local = HandheldRoomCamera(scene, centroid, i, n, options.seed);
    } else if (scene.type == SynthSceneType::kRoom) {
      const double rb = RayToPolygon(scene.floor_polygon, centroid, dir);
      ATLASGS_CHECK(rb < 1e29, "synth: trajectory origin outside the floor plan");
      const Vec2 p = centroid + 0.45 * rb * dir;
      const double z = 1.5 + 0.15 * std::sin(2 * kPi * 3 * s);
      const double yaw = phi + kPi + 0.35 * std::sin(2 * kPi * 2 * s);
      const double pitch = -0.12 + 0.42 * std::sin(2 * kPi * i / 6.0);
      const double roll = 0.04 * std::sin(2 * kPi * 5 * s);
      cam_from_local = LookCamera(Vec3(p.x(), p.y(), z), yaw, pitch, roll);
    } else {
      const bool elevated = i % 3 == 2;
      const Vec2 p = (elevated ? -2.0 : -4.0) * dir;
      const double z = elevated ? 10.0 + 4.0 * (0.5 + 0.5 * std::sin(2 * kPi * 2 * s)) : 1.7;
      const double pitch = elevated ? -0.38 : 0.17;
      const double yaw = phi + 0.2 * std::sin(2 * kPi * 3 * s);
      cam_from_local = LookCamera(Vec3(p.x(), p.y(), z), yaw, pitch, 0.02 * std::sin(2 * kPi * 4 * s));
    }
    Camera cam;
    cam.intrinsics = k;
    cam.cam_from_world = cam_from_local * local_from_world;
    cameras.push_back(cam);
  }
  return cameras;
}

}  // namespace atlasgs
