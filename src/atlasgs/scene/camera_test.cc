#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/look_at.h"

#include <gtest/gtest.h>

#include <random>

namespace atlasgs {
namespace {

TEST(Camera, QuaternionRoundTripAndProjection) {
  Eigen::Vector4d q(0.9, 0.1, -0.3, 0.2);
  q.normalize();
  Rigid3 pose = Rigid3::FromQuaternionWxyz(q, Eigen::Vector3d(0.5, -1, 2));
  EXPECT_TRUE(pose.QuaternionWxyz().isApprox(q, 1e-12));
  Camera cam{{640, 480, 500, 510, 300.5, 250.25}, pose};
  const Eigen::Vector3d x_world(0.3, 0.2, 1.5);
  const Eigen::Vector3d pix = cam.Project(x_world);
  // The ray through the projected pixel, scaled by depth, lands back on the point.
  const Eigen::Vector3d back = cam.Center() + pix.z() * cam.RayDirectionInWorld(pix.x(), pix.y());
  EXPECT_LT((back - x_world).norm(), 1e-12);
  EXPECT_TRUE((pose.Inverse() * pose).rotation.isIdentity(1e-12));
}

// A sphere the frustum culls holds no point that projects inside the image; spheres inside or across
// its edges are kept; the test is tight to within the sphere's radius.
TEST(Camera, ViewFrustumCullsOnlySpheresWithNoPointInTheImage) {
  Eigen::Vector4d q(0.9, 0.1, -0.3, 0.2);
  const Camera cam{{160, 120, 130, 125, 70.5, 66.0}, Rigid3::FromQuaternionWxyz(q.normalized(), Eigen::Vector3d(0.5, -1, 2))};
  const ViewFrustum frustum(cam, 160, 120);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  int culled = 0, kept = 0;
  for (int s = 0; s < 4000; ++s) {
    const Eigen::Vector3d centre = cam.Center() + 4 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    const double radius = 0.02 + 0.5 * (u(rng) + 1);
    if (!frustum.SphereOutside(centre, radius)) {
      ++kept;
      continue;
    }
    ++culled;
    for (int i = 0; i < 300; ++i) {
      Eigen::Vector3d d(u(rng), u(rng), u(rng));
      // Half on the sphere's surface, where a wrong cull would show first, half inside it.
      if (i % 2 == 0 || d.norm() > 1) d.normalize();
      const Eigen::Vector3d p = cam.Project(centre + radius * d);
      ASSERT_FALSE(p.z() > 0 && p.x() >= 0 && p.x() < 160 && p.y() >= 0 && p.y() < 120)
          << "sphere " << s << " was culled but point " << i << " projects to " << p.transpose();
    }
  }
  EXPECT_GT(culled, 1000);
  EXPECT_GT(kept, 500);
  // On the optical axis: kept. Beyond the left edge by more than its radius: culled; by less: kept.
  const Eigen::Matrix3d world_from_cam = cam.cam_from_world.rotation.transpose();
  const auto at_cam = [&](double x, double y, double z) -> Eigen::Vector3d {
    return cam.Center() + world_from_cam * Eigen::Vector3d(x, y, z);
  };
  EXPECT_FALSE(frustum.SphereOutside(at_cam(0, 0, 5), 0.1));
  const double left_x = (0 - 70.5) / 130 * 5;  // x of the left edge at z = 5
  const Eigen::Vector3d n = Eigen::Vector3d(130, 0, 70.5).normalized();
  EXPECT_TRUE(frustum.SphereOutside(at_cam(left_x - 0.11 / n.x(), 0, 5), 0.1));
  EXPECT_FALSE(frustum.SphereOutside(at_cam(left_x - 0.09 / n.x(), 0, 5), 0.1));
  EXPECT_TRUE(frustum.SphereOutside(at_cam(0, 0, -1), 0.5));  // behind
}

TEST(Camera, ResizeKeepsTheImagePlaneGeometry) {
  Intrinsics k{640, 480, 500, 500, 320, 240};
  Intrinsics half = k.Resized(320, 240);
  EXPECT_DOUBLE_EQ(half.fx, 250);
  EXPECT_DOUBLE_EQ(half.cx, 160);  // centred stays centred with pixel-corner origin
  EXPECT_EQ(DownscaledSize(481, 2.0), 241);
}

}  // namespace
}  // namespace atlasgs

namespace atlasgs {
namespace {
TEST(Camera, DecomposeProjectionRecoversKAndPose) {
  Eigen::Matrix3d K;
  K << 420.5, 0, 190.25, 0, 415.0, 201.0, 0, 0, 1;
  Rigid3 pose = Rigid3::FromQuaternionWxyz(Eigen::Vector4d(0.3, -0.5, 0.7, 0.2).normalized(),
                                           Eigen::Vector3d(1.5, -0.25, 3.0));
  for (double scale : {1.0, -2.5, 1e-3}) {
    Eigen::Matrix<double, 3, 4> P = scale * K * pose.Matrix().topRows<3>();
    Eigen::Matrix3d K2;
    Rigid3 pose2;
    DecomposeProjectionMatrix(P, &K2, &pose2);
    EXPECT_LT((K2 - K).norm() / K.norm(), 1e-12);
    EXPECT_LT((pose2.Matrix() - pose.Matrix()).norm(), 1e-10);
  }
}
}  // namespace
}  // namespace atlasgs

namespace atlasgs {
namespace {

// The target lands on the principal point, world up points up the image (-y), and the pose is a
// rotation; looking straight along `up` still gives a valid camera.
TEST(Camera, LookAtPutsTheTargetAtTheCentreWithUpUp) {
  const Intrinsics k{64, 48, 50, 50, 32, 24};
  const Eigen::Vector3d eye(1, 2, 0.5), target(4, -1, 1.5), up(0, 0, 1);
  const Camera cam = LookAt(eye, target, up, k);
  const Eigen::Vector3d p = cam.Project(target);
  EXPECT_NEAR(p.x(), 32, 1e-9);
  EXPECT_NEAR(p.y(), 24, 1e-9);
  EXPECT_LT(cam.Project(target + 0.3 * up).y(), 24);
  EXPECT_NEAR((cam.Center() - eye).norm(), 0, 1e-12);
  const Eigen::Matrix3d r = cam.cam_from_world.rotation;
  EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1, 1e-12);
  const Camera down = LookAt(eye, eye - up, up, k);
  EXPECT_NEAR(down.cam_from_world.rotation.determinant(), 1, 1e-12);
  EXPECT_NEAR(down.Project(eye - up).x(), 32, 1e-9);
}

}  // namespace
}  // namespace atlasgs
