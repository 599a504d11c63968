#include "atlasgs/eval/mesh_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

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

// Labels one-hot averaged per voxel: the majority wins, the lowest class on a tie, and the points are
// those of the unlabelled downsampling.
TEST(MeshMetrics, VoxelDownsampleCarriesTheMajorityLabel) {
  SurfacePoints s;
  auto add = [&](double x, int label) {
    s.points.emplace_back(x, 0.01, 0.01);
    s.normals.emplace_back(0, 0, 1);
    s.labels.push_back(label);
  };
  // Voxels of 0.1 m from x = -0.05 (Open3D's grid starts half a voxel below the minimum).
  add(0.00, 0), add(0.01, 1), add(0.02, 1), add(0.03, 1);  // floor 3 : wall 1
  add(0.20, 2), add(0.21, 0), add(0.22, 2), add(0.23, 0);  // tie: wall (0) before ceiling (2)
  add(0.40, kNoLabel), add(0.41, kNoLabel), add(0.42, 3);  // unlabelled majority
  add(0.60, kNoLabel), add(0.61, 3);                        // tie: the class
  const SurfacePoints d = VoxelDownsample(s, 0.1);
  SurfacePoints unlabelled = s;
  unlabelled.labels.clear();
  const SurfacePoints plain = VoxelDownsample(unlabelled, 0.1);
  EXPECT_EQ(d.points, plain.points);
  EXPECT_EQ(d.normals, plain.normals);
  EXPECT_TRUE(plain.labels.empty());
  ASSERT_EQ(d.points.size(), 4u);
  ASSERT_TRUE(d.HasLabels());
  std::map<int, int> label_at;  // voxel (by x) -> label; the output order is Open3D's
  for (size_t i = 0; i < d.points.size(); ++i) label_at[int(std::floor(d.points[i].x() * 5 + 0.5))] = d.labels[i];
  EXPECT_EQ(label_at, (std::map<int, int>{{0, 1}, {1, 0}, {2, kNoLabel}, {3, 3}}));
}

// GT: a floor (class 1) and, 1 m above, a ceiling (class 2); the prediction is the floor only. The
// floor's recall is 1, the ceiling's 0, and no predicted point is a ceiling point (its precision n/a,
// its F-score 0); walls and other have no GT points (n/a throughout). The totals are those of the
// unlabelled computation, bit for bit.
TEST(MeshMetrics, PerClassOfTwoPlanesWithOnePredicted) {
  const TriangleMesh floor = Plane(4, 1.0, 0.0), ceiling = Plane(4, 1.0, 1.0);
  const TriangleMesh gt_mesh = testing_meshes::Append(floor, ceiling);
  std::vector<int> faces;
  SurfacePoints gt = SampleSurface(gt_mesh, 40000, 1, &faces);
  for (int f : faces) gt.labels.push_back(size_t(f) < floor.triangles.size() ? 1 : 2);
  const SurfacePoints pred = SampleSurface(floor, 20000, 2);
  const ReconstructionMetrics m = ComputeMetrics(pred, gt, {});
  ASSERT_EQ(m.per_class.size(), size_t(kNumSemanticClasses));
  const ClassMetrics &wall = m.per_class[0], &fl = m.per_class[1], &ce = m.per_class[2];
  EXPECT_DOUBLE_EQ(*fl.recall, 1.0);
  EXPECT_DOUBLE_EQ(*fl.precision, 1.0);
  EXPECT_DOUBLE_EQ(*fl.fscore, 1.0);
  EXPECT_LT(*fl.accuracy, 0.01);
  EXPECT_EQ(fl.num_pred, 20000u);
  EXPECT_DOUBLE_EQ(*ce.recall, 0.0);
  EXPECT_NEAR(*ce.completeness, 1.0, 1e-3);
  EXPECT_FALSE(ce.precision.has_value());
  EXPECT_FALSE(ce.accuracy.has_value());
  EXPECT_DOUBLE_EQ(*ce.fscore, 0.0);
  EXPECT_EQ(ce.num_pred, 0u);
  EXPECT_EQ(fl.num_gt + ce.num_gt, 40000u);
  EXPECT_NEAR(double(ce.num_gt) / 40000, 0.5, 0.02);
  for (const ClassMetrics* c : {&wall, &m.per_class[3]}) {
    EXPECT_EQ(c->num_gt, 0u);
    EXPECT_FALSE(c->recall || c->precision || c->fscore || c->accuracy || c->completeness);
  }
  SurfacePoints gt_plain = gt;
  gt_plain.labels.clear();
  testing_meshes::ExpectSameTotals(m, ComputeMetrics(pred, gt_plain, {}));
  EXPECT_DOUBLE_EQ(m.recall, fl.num_gt / 40000.0);
}

// A floor predicted exactly and a wall predicted 7 cm off: the floor's precision is 1, the wall's 0,
// and the class counts add up to the totals.
TEST(MeshMetrics, PerClassPrecisionWithOneClassOffset) {
  const Eigen::Matrix3d to_yz = (Eigen::Matrix3d() << 0, 0, 1, 1, 0, 0, 0, 1, 0).finished();  // (a,b,c) -> (c,a,b)
  const TriangleMesh floor = Plane(50, 1.0, 0.0);
  const TriangleMesh wall = testing_meshes::Transformed(Plane(50, 1.0, 0.0), to_yz, {3, 0, 0});  // x = 3
  const TriangleMesh wall_off = testing_meshes::Transformed(Plane(50, 1.0, 0.0), to_yz, {3.07, 0, 0});
  const TriangleMesh gt_mesh = testing_meshes::Append(floor, wall);
  std::vector<int> face_labels(floor.triangles.size(), 1);
  face_labels.resize(gt_mesh.triangles.size(), 0);
  SurfacePoints gt = MeshVertices(gt_mesh);
  gt.labels = VertexLabels(gt_mesh, face_labels);
  const SurfacePoints pred = MeshVertices(testing_meshes::Append(floor, wall_off));
  const ReconstructionMetrics m = ComputeMetrics(pred, gt, {});
  ASSERT_EQ(m.per_class.size(), 4u);
  EXPECT_DOUBLE_EQ(*m.per_class[1].precision, 1.0);
  EXPECT_NEAR(*m.per_class[1].accuracy, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(*m.per_class[0].precision, 0.0);
  EXPECT_NEAR(*m.per_class[0].accuracy, 0.07, 1e-9);
  EXPECT_NEAR(*m.per_class[0].completeness, 0.07, 1e-9);
  EXPECT_DOUBLE_EQ(*m.per_class[0].recall, 0.0);
  EXPECT_EQ(m.per_class[0].num_pred + m.per_class[1].num_pred, m.num_pred);
  EXPECT_EQ(m.per_class[0].num_gt + m.per_class[1].num_gt, m.num_gt);
  EXPECT_DOUBLE_EQ(m.precision, (m.per_class[1].num_pred * 1.0) / m.num_pred);
  EXPECT_NEAR(m.precision, 0.5, 1e-12);
  // Labels of another length are an error.
  gt.labels.pop_back();
  EXPECT_THROW(ComputeMetrics(pred, gt, {}), std::exception);
}

// The face of each sample holds it; asking for the faces changes no sample.
TEST(MeshMetrics, SamplingReportsTheFaceOfEachSample) {
  const TriangleMesh mesh = testing_meshes::Box({0, 0, 0}, {2, 1, 0.5});
  std::vector<int> faces;
  const SurfacePoints a = SampleSurface(mesh, 5000, 3, &faces), b = SampleSurface(mesh, 5000, 3);
  EXPECT_EQ(a.points, b.points);
  ASSERT_EQ(faces.size(), 5000u);
  for (size_t i = 0; i < faces.size(); ++i) {
    const Eigen::Vector3i& f = mesh.triangles[faces[i]];
    ASSERT_TRUE(testing_meshes::InTriangle(a.points[i], mesh.vertices[f[0]], mesh.vertices[f[1]], mesh.vertices[f[2]]))
        << "sample " << i << ", face " << faces[i];
  }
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
