#include "atlasgs/eval/mesh_metrics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "atlasgs/eval/test_meshes.h"

namespace atlasgs {
namespace {

using testing_meshes::Plane;

// Same grid shifted along its normal: every point's nearest neighbour is the one straight below, at
// exactly the shift.
TEST(MeshMetrics, PlaneShiftedBy3cmOnVertices) {
  const SurfacePoints gt = MeshVertices(Plane(50, 1.0, 0.0));
  const SurfacePoints pred = MeshVertices(Plane(50, 1.0, 0.03));
  const ReconstructionMetrics m = ComputeMetrics(pred, gt, {});
  EXPECT_NEAR(m.accuracy, 0.03, 1e-12);
  EXPECT_NEAR(m.completeness, 0.03, 1e-12);
  EXPECT_NEAR(m.chamfer, 0.03, 1e-12);
  EXPECT_DOUBLE_EQ(m.precision, 1.0);
  EXPECT_DOUBLE_EQ(m.recall, 1.0);
  EXPECT_DOUBLE_EQ(m.fscore, 1.0);
  ASSERT_TRUE(m.has_normal_consistency);
  EXPECT_NEAR(m.normal_consistency, 1.0, 1e-12);
  EXPECT_EQ(m.num_pred, 51u * 51u);
}

TEST(MeshMetrics, PlaneShiftedBy7cmOnVertices) {
  const ReconstructionMetrics m =
      ComputeMetrics(MeshVertices(Plane(50, 1.0, 0.07)), MeshVertices(Plane(50, 1.0, 0.0)), {});
  EXPECT_NEAR(m.accuracy, 0.07, 1e-12);
  EXPECT_NEAR(m.completeness, 0.07, 1e-12);
  EXPECT_DOUBLE_EQ(m.precision, 0.0);
  EXPECT_DOUBLE_EQ(m.recall, 0.0);
  EXPECT_DOUBLE_EQ(m.fscore, 0.0);
  // A 10 cm threshold accepts them all.
  MetricOptions loose;
  loose.threshold = 0.1;
  EXPECT_DOUBLE_EQ(ComputeMetrics(MeshVertices(Plane(50, 1.0, 0.07)), MeshVertices(Plane(50, 1.0, 0.0)), loose).fscore,
                   1.0);
}

// With 200k surface samples per 1 m^2 the lateral gap to the nearest sample is ~1 mm, so the distances
// are the shift to within a fraction of a millimetre.
TEST(MeshMetrics, PlaneShiftedOnSurfaceSamples) {
  for (double shift : {0.03, 0.07}) {
    const SurfacePoints gt = SampleSurface(Plane(4, 1.0, 0.0), 200000, 1);
    const SurfacePoints pred = SampleSurface(Plane(4, 1.0, shift), 200000, 2);
    const ReconstructionMetrics m = ComputeMetrics(pred, gt, {});
    EXPECT_NEAR(m.accuracy, shift, 3e-4) << shift;
    EXPECT_NEAR(m.completeness, shift, 3e-4) << shift;
    EXPECT_DOUBLE_EQ(m.fscore, shift < 0.05 ? 1.0 : 0.0) << shift;
    EXPECT_NEAR(m.normal_consistency, 1.0, 1e-12);
  }
}

// Surface lattice of a cube {0,1,2}^3 * h (26 points) vs its 8 corners. Accuracy 0 (the corners are GT
// points); the 12 edge midpoints are h from a corner, the 6 face centres h*sqrt(2).
TEST(MeshMetrics, CubeVsSubsampledCube) {
  const double h = 0.04;
  SurfacePoints gt, pred;
  for (int i = 0; i <= 2; ++i)
    for (int j = 0; j <= 2; ++j)
      for (int k = 0; k <= 2; ++k) {
        if (i == 1 && j == 1 && k == 1) continue;  // interior
        gt.points.emplace_back(h * i, h * j, h * k);
        if (i % 2 == 0 && j % 2 == 0 && k % 2 == 0) pred.points.emplace_back(h * i, h * j, h * k);
      }
  ASSERT_EQ(gt.points.size(), 26u);
  ASSERT_EQ(pred.points.size(), 8u);
  const ReconstructionMetrics m = ComputeMetrics(pred, gt, {});
  EXPECT_NEAR(m.accuracy, 0.0, 1e-15);
  EXPECT_NEAR(m.completeness, h * (12 + 6 * std::sqrt(2.0)) / 26, 1e-12);
  EXPECT_NEAR(m.chamfer, h * (12 + 6 * std::sqrt(2.0)) / 52, 1e-12);
  EXPECT_DOUBLE_EQ(m.precision, 1.0);
  EXPECT_NEAR(m.recall, 20.0 / 26.0, 1e-12);  // h = 4 cm < 5 cm <= 5.66 cm
  EXPECT_NEAR(m.fscore, 20.0 / 23.0, 1e-12);  // 2 * (20/26) / (1 + 20/26)
  EXPECT_FALSE(m.has_normal_consistency);
}

// Every normal of a plane tilted by 30 degrees disagrees with every GT normal by 30 degrees.
TEST(MeshMetrics, NormalConsistencyOfTiltedPlane) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const SurfacePoints gt = SampleSurface(Plane(4, 1.0, 0.0), 20000, 3);
  const SurfacePoints pred = SampleSurface(testing_meshes::Transformed(Plane(4, 1.0, 0.0), r, {0, 0, 0.1}), 20000, 4);
  const ReconstructionMetrics m = ComputeMetrics(pred, gt, {});
  EXPECT_NEAR(m.nc_accuracy, std::cos(M_PI / 6), 1e-9);
  EXPECT_NEAR(m.nc_completeness, std::cos(M_PI / 6), 1e-9);
  EXPECT_NEAR(m.normal_consistency, std::cos(M_PI / 6), 1e-9);
}

TEST(MeshMetrics, SamplingIsDeterministicAreaUniformAndOnTheSurface) {
  // Two unit squares side by side, the right one split into 2x2 quads: equal areas, unequal triangles.
  TriangleMesh mesh = testing_meshes::Append(Plane(1, 1.0, 0.0),
                                             testing_meshes::Transformed(Plane(2, 1.0, 0.0), Eigen::Matrix3d::Identity(), {1, 0, 0}));
  const SurfacePoints a = SampleSurface(mesh, 40000, 7), b = SampleSurface(mesh, 40000, 7);
  const SurfacePoints c = SampleSurface(mesh, 40000, 8);
  EXPECT_EQ(a.points, b.points);
  EXPECT_NE(a.points, c.points);
  int right = 0;
  for (const auto& p : a.points) {
    EXPECT_EQ(p.z(), 0.0);
    EXPECT_GE(p.x(), 0.0);
    EXPECT_LE(p.x(), 2.0);
    right += p.x() > 1.0;
  }
  EXPECT_NEAR(right / 40000.0, 0.5, 0.02);  // 4 sigma ~ 0.01
}

TEST(MeshMetrics, VoxelDownsampleKeepsOnePointPerVoxel) {
  const SurfacePoints v = MeshVertices(Plane(100, 1.0, 0.0));  // 1 cm grid
  const SurfacePoints d = VoxelDownsample(v, 0.1);
  EXPECT_GE(d.points.size(), 100u);
  EXPECT_LE(d.points.size(), 121u);
  ASSERT_TRUE(d.HasNormals());
  for (const auto& n : d.normals) EXPECT_NEAR(std::abs(n.z()), 1.0, 1e-9);
}

TEST(MeshMetrics, RejectsEmptyInputsAndBadThreshold) {
  const SurfacePoints p = MeshVertices(Plane(2, 1.0, 0.0));
  EXPECT_THROW(ComputeMetrics(SurfacePoints{}, p, {}), std::exception);
  EXPECT_THROW(ComputeMetrics(p, SurfacePoints{}, {}), std::exception);
  MetricOptions bad;
  bad.threshold = 0;
  EXPECT_THROW(ComputeMetrics(p, p, bad), std::exception);
}

}  // namespace
}  // namespace atlasgs
