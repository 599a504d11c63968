#include "atlasgs/scene/camera.h"

#include <gtest/gtest.h>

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

TEST(Camera, ResizeKeepsTheImagePlaneGeometry) {
  Intrinsics k{640, 480, 500, 500, 320, 240};
  Intrinsics half = k.Resized(320, 240);
  EXPECT_DOUBLE_EQ(half.fx, 250);
  EXPECT_DOUBLE_EQ(half.cx, 160);  // centred stays centred with pixel-corner origin
  EXPECT_EQ(DownscaledSize(481, 2.0), 241);
}

}  // namespace
}  // namespace atlasgs
