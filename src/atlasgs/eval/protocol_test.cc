#include "atlasgs/eval/protocol.h"

#include <gtest/gtest.h>

#include "atlasgs/eval/test_meshes.h"

namespace atlasgs {
namespace {

using testing_meshes::Append;
using testing_meshes::Box;
using testing_meshes::Plane;
using testing_meshes::Transformed;

TEST(Protocol, SettingsAreTheReferences) {
  const ProtocolSpec replica = GetProtocol("replica");
  EXPECT_DOUBLE_EQ(replica.obb_crop_scale, 1.05);
  EXPECT_EQ(replica.surface_samples, 200000u);
  EXPECT_FALSE(replica.refuse_cull);
  EXPECT_DOUBLE_EQ(replica.downsample_voxel, 0.0);
  for (const char* name : {"scannet", "scannetpp"}) {
    const ProtocolSpec s = GetProtocol(name);
    EXPECT_TRUE(s.refuse_cull);
    EXPECT_DOUBLE_EQ(s.refuse.voxel_size, 0.01);
    EXPECT_DOUBLE_EQ(s.refuse.Truncation(), 0.03);
    EXPECT_DOUBLE_EQ(s.refuse.depth_cut, 5.0);
    EXPECT_DOUBLE_EQ(s.downsample_voxel, 0.02);
    EXPECT_EQ(s.surface_samples, 0u);
  }
  EXPECT_FALSE(replica.gt_visible_cull);
  const ProtocolSpec city = GetProtocol("matrixcity");
  EXPECT_FALSE(city.refuse_cull);
  EXPECT_DOUBLE_EQ(city.obb_crop_scale, 0.0);
  EXPECT_DOUBLE_EQ(city.downsample_voxel, 0.02);
  for (const auto& n : ProtocolNames()) EXPECT_DOUBLE_EQ(GetProtocol(n).metrics.threshold, 0.05);
  EXPECT_THROW(GetProtocol("dtu"), std::exception);
}

// Replica on a room evaluated against itself plus a stray piece outside the GT box: the piece is
// cropped, the rest matches exactly.
TEST(Protocol, ReplicaCropsAndMatchesItself) {
  const TriangleMesh gt = Box({0, 0, 0}, {2, 1.5, 1.2});
  const TriangleMesh stray = Transformed(Plane(2, 1.0, 0.0), Eigen::Matrix3d::Identity(), {10, 10, 1});
  const ProtocolSpec p = GetProtocol("replica");  // 200k samples on 15.6 m^2: ~1 cm apart
  const EvalReport r = EvaluateMesh(Append(gt, stray), gt, p);
  EXPECT_EQ(r.culled_triangles, gt.triangles.size());
  EXPECT_LT(r.metrics.accuracy, 0.01);
  EXPECT_LT(r.metrics.completeness, 0.01);
  EXPECT_DOUBLE_EQ(r.metrics.fscore, 1.0);
  // Samples within a few mm of an edge may find their neighbour on the perpendicular face (|dot| = 0):
  // about 1 % of them.
  EXPECT_GT(r.metrics.normal_consistency, 0.98);
  EXPECT_LT(r.metrics.normal_consistency, 1.0);
  // Deterministic.
  EXPECT_EQ(EvaluateMesh(Append(gt, stray), gt, p).metrics.accuracy, r.metrics.accuracy);
  const nlohmann::json j = ToJson(r);
  EXPECT_EQ(j["protocol"], "replica");
  EXPECT_DOUBLE_EQ(j["fscore"].get<double>(), r.metrics.fscore);
  EXPECT_NE(FormatTable(r).find("F-score"), std::string::npos);
}

TEST(Protocol, MatrixCityOnShiftedPlane) {
  ProtocolSpec p = GetProtocol("matrixcity");
  // 1 cm grids downsampled at 2 cm stay aligned grids of averaged points, 3 cm apart vertically.
  const EvalReport r = EvaluateMesh(Plane(100, 1.0, 0.03), Plane(100, 1.0, 0.0), p);
  EXPECT_NEAR(r.metrics.accuracy, 0.03, 1e-9);
  EXPECT_NEAR(r.metrics.completeness, 0.03, 1e-9);
  EXPECT_DOUBLE_EQ(r.metrics.fscore, 1.0);
}

TEST(Protocol, OptionalFrustumCullRemovesUnseenPrediction) {
  // Camera at the origin looking along +x at the GT wall x = 2; a stray piece behind it at x = -2.
  const TriangleMesh wall = testing_meshes::Transformed(Plane(10, 1.0, 0.0),
      (Eigen::Matrix3d() << 0, 0, 1, 1, 0, 0, 0, 1, 0).finished(), {2, -0.5, -0.5});
  const TriangleMesh stray = testing_meshes::Transformed(wall, Eigen::Matrix3d::Identity(), {-4, 0, 0});
  Camera c;
  c.intrinsics = {64, 48, 40, 40, 32, 24};
  c.cam_from_world.rotation << 0, 1, 0, 0, 0, 1, 1, 0, 0;  // cam z = world x, cam x = world y
  ProtocolSpec p = GetProtocol("matrixcity");
  p.downsample_voxel = 0;
  const EvalReport plain = EvaluateMesh(Append(wall, stray), wall, p);
  EXPECT_NEAR(plain.metrics.precision, 0.5, 1e-12);
  p.frustum_cull = true;
  EXPECT_THROW(EvaluateMesh(Append(wall, stray), wall, p), std::exception);
  const EvalReport culled = EvaluateMesh(Append(wall, stray), wall, p, {c});
  EXPECT_EQ(culled.culled_triangles, wall.triangles.size());
  EXPECT_DOUBLE_EQ(culled.metrics.precision, 1.0);
  EXPECT_NEAR(culled.metrics.accuracy, 0.0, 1e-12);
}

// A 200 m ground of two triangles (split along y = x) under one camera 2 m above it looking straight
// down (footprint 3.2 x 2.4 m), and a 4 x 3 m patch of the ground around the footprint.
struct StreetScene {
  TriangleMesh ground = Transformed(Plane(1, 200.0, 0.0), Eigen::Matrix3d::Identity(), {-100, -100, 0});
  TriangleMesh patch = Transformed(Plane(80, 1.0, 0.0), Eigen::Vector3d(4, 3, 1).asDiagonal(), {-2, -1.5, 0});
  Camera camera;
  StreetScene() {
    camera.intrinsics = {64, 48, 40, 40, 32, 24};
    camera.cam_from_world.rotation << 1, 0, 0, 0, -1, 0, 0, 0, -1;
    camera.cam_from_world.translation = Eigen::Vector3d(0, 0, 2);
  }
};

// StreetScene with the patch as the prediction. Against the whole GT, recall is the patch's share of
// the ground (0.03 %); the street protocol keeps only the footprint (to within one 0.1 m split), which
// the patch covers, and the patch outside it counts against precision.
TEST(Protocol, StreetCutsTheGtToWhatTheCamerasSee) {
  const StreetScene s;
  const TriangleMesh &ground = s.ground, &patch = s.patch;
  const Camera& c = s.camera;
  ProtocolSpec p = GetProtocol("street");
  EXPECT_TRUE(p.gt_visible_cull);
  EXPECT_EQ(p.surface_samples, 200000u);
  EXPECT_THROW(EvaluateMesh(patch, ground, p), std::exception);  // needs the cameras
  const EvalReport r = EvaluateMesh(patch, ground, p, {c});
  EXPECT_GT(r.gt_visible_triangles, 0u);
  EXPECT_GT(r.metrics.recall, 0.999);
  const double footprint = 3.2 * 2.4, band = 2 * (3.2 + 2.4) * 0.1;
  EXPECT_GT(r.metrics.precision, footprint / 12.0);
  EXPECT_LT(r.metrics.precision, (footprint + band) / 12.0 + 0.01);
  p.gt_visible_cull = false;
  EXPECT_LT(EvaluateMesh(patch, ground, p).metrics.recall, 0.001);
}

// The metrics of a labelled GT against those of the same GT without labels: the same totals, bit for
// bit, and class counts that add up to them.
void ExpectSameTotals(const EvalReport& labelled, const EvalReport& plain) {
  testing_meshes::ExpectSameTotals(labelled.metrics, plain.metrics);
  size_t pred = 0, gt = 0;
  for (const ClassMetrics& c : labelled.metrics.per_class) pred += c.num_pred, gt += c.num_gt;
  EXPECT_EQ(pred, labelled.metrics.num_pred);
  EXPECT_EQ(gt, labelled.metrics.num_gt);
}

// Replica on a labelled GT of two planes (a 2 x 1 m floor, class 1, and 0.5 m above it a ceiling,
// class 2) with the floor predicted: per class in the report, the JSON (n/a as null) and the table.
TEST(Protocol, PerClassOfTwoPlanesWithOnePredicted) {
  const TriangleMesh floor = Transformed(Plane(4, 1.0, 0.0), Eigen::Vector3d(2, 1, 1).asDiagonal(), {0, 0, 0});
  const TriangleMesh gt = Append(floor, Transformed(floor, Eigen::Matrix3d::Identity(), {0, 0, 0.5}));
  std::vector<int> labels(floor.triangles.size(), 1);
  labels.resize(gt.triangles.size(), 2);
  ProtocolSpec p = GetProtocol("replica");
  p.surface_samples = 50000;
  const EvalReport r = EvaluateMesh(floor, gt, p, {}, {}, labels);
  ExpectSameTotals(r, EvaluateMesh(floor, gt, p));
  EXPECT_EQ(r.culled_triangles, floor.triangles.size());
  const auto& pc = r.metrics.per_class;
  EXPECT_DOUBLE_EQ(*pc[1].recall, 1.0);
  EXPECT_DOUBLE_EQ(*pc[1].precision, 1.0);
  EXPECT_DOUBLE_EQ(*pc[2].recall, 0.0);
  EXPECT_EQ(pc[2].num_pred, 0u);
  EXPECT_NEAR(r.metrics.recall, 0.5, 0.01);
  const nlohmann::json j = ToJson(r);
  ASSERT_TRUE(j.contains("per_class"));
  EXPECT_DOUBLE_EQ(j["per_class"]["floor"]["fscore"].get<double>(), 1.0);
  EXPECT_TRUE(j["per_class"]["ceiling"]["precision"].is_null());
  EXPECT_DOUBLE_EQ(j["per_class"]["ceiling"]["fscore"].get<double>(), 0.0);
  EXPECT_TRUE(j["per_class"]["wall"]["recall"].is_null());
  EXPECT_EQ(j["per_class"]["wall"]["num_gt"], 0);
  EXPECT_EQ(j["per_class"]["floor"]["num_pred"], 50000);
  const std::string table = FormatTable(r);
  EXPECT_NE(table.find("per class"), std::string::npos) << table;
  EXPECT_NE(table.find("  ceiling      n/a"), std::string::npos) << table;
  EXPECT_EQ(ToJson(EvaluateMesh(floor, gt, p)).count("per_class"), 0u);
  EXPECT_THROW(EvaluateMesh(floor, gt, p, {}, {}, std::vector<int>(3, 0)), std::exception);
}

// StreetScene with its ground's two triangles labelled 0 (x > y) and 1 (x < y). The cut keeps a region
// symmetric about the origin, which the diagonal halves: each class holds half the GT points only if
// each piece of the cut carries the label of its own triangle.
TEST(Protocol, StreetCarriesLabelsThroughTheCut) {
  const StreetScene s;
  const TriangleMesh &ground = s.ground, &patch = s.patch;
  const Camera& c = s.camera;
  ASSERT_EQ(ground.triangles.size(), 2u);
  ProtocolSpec p = GetProtocol("street");
  p.surface_samples = 50000;
  const EvalReport r = EvaluateMesh(patch, ground, p, {c}, {}, {0, 1});
  ExpectSameTotals(r, EvaluateMesh(patch, ground, p, {c}));
  const auto& pc = r.metrics.per_class;
  EXPECT_NEAR(double(pc[0].num_gt) / r.metrics.num_gt, 0.5, 0.01);
  EXPECT_NEAR(double(pc[0].num_pred) / r.metrics.num_pred, 0.5, 0.01);
  EXPECT_GT(*pc[0].recall, 0.999);
  EXPECT_GT(*pc[1].recall, 0.999);
  EXPECT_FALSE(pc[2].recall.has_value());
}

// Vertex protocol (matrixcity: vertices downsampled at 2 cm) on a dense labelled room whose prediction
// lacks the ceiling: floor and walls are recalled, the ceiling only along its edges.
TEST(Protocol, PerClassOnVerticesOfARoom) {
  const int n = 100;
  const TriangleMesh gt = testing_meshes::DenseBox({-1, -0.75, -0.6}, {1, 0.75, 0.6}, n);
  // DenseBox's faces in order: x-, x+, y-, y+ (walls), z- (floor), z+ (ceiling), 2 n^2 triangles each.
  const size_t per_face = 2 * n * n;
  std::vector<int> labels(4 * per_face, 0);
  labels.resize(5 * per_face, 1);
  labels.resize(6 * per_face, 2);
  TriangleMesh pred = gt;  // without the ceiling's triangles and vertices (the last of each)
  pred.triangles.resize(5 * per_face);
  pred.vertices.resize(5 * (n + 1) * (n + 1));
  const ProtocolSpec p = GetProtocol("matrixcity");
  const EvalReport r = EvaluateMesh(pred, gt, p, {}, {}, labels);
  ExpectSameTotals(r, EvaluateMesh(pred, gt, p));
  const auto& pc = r.metrics.per_class;
  EXPECT_DOUBLE_EQ(*pc[0].recall, 1.0);
  EXPECT_DOUBLE_EQ(*pc[1].recall, 1.0);
  EXPECT_DOUBLE_EQ(*pc[1].precision, 1.0);
  EXPECT_LT(*pc[2].recall, 0.2);
  // The floor holds 2 x 1.5 of the room's 14.4 m^2.
  EXPECT_NEAR(double(pc[1].num_gt) / r.metrics.num_gt, 3.0 / 14.4, 0.03);
  EXPECT_FALSE(pc[3].recall.has_value());
}

TEST(Protocol, RefusionProtocolsNeedCameras) {
  const TriangleMesh gt = Box({0, 0, 0}, {4, 3, 2.5});
  EXPECT_THROW(EvaluateMesh(gt, gt, GetProtocol("scannet")), std::exception);
}

// Inside a room with cameras at its centre looking at the four walls, re-fusion culling reproduces
// the room's walls and the metrics against the room are near perfect.
TEST(Protocol, ScanNetRefusionInsideARoom) {
  const TriangleMesh gt = testing_meshes::DenseBox({-1, -0.75, -0.6}, {1, 0.75, 0.6}, 100);
  std::vector<Camera> cams;
  for (int k = 0; k < 4; ++k) {
    Camera c;
    c.intrinsics = {64, 48, 30, 30, 32, 24};  // wide view
    // Camera looking along world direction (cos, sin, 0) with y down = -z world.
    const double a = k * M_PI / 2;
    Eigen::Matrix3d world_from_cam;
    world_from_cam.col(2) = Eigen::Vector3d(std::cos(a), std::sin(a), 0);
    world_from_cam.col(1) = Eigen::Vector3d(0, 0, -1);
    world_from_cam.col(0) = world_from_cam.col(1).cross(world_from_cam.col(2));
    c.cam_from_world.rotation = world_from_cam.transpose();
    cams.push_back(c);
  }
  const EvalReport r = EvaluateMesh(gt, gt, GetProtocol("scannet"), cams);
  EXPECT_EQ(r.cull_cameras, 4);
  EXPECT_LT(r.metrics.accuracy, 0.01);
  EXPECT_GT(r.metrics.precision, 0.99);
  // The cameras miss parts of floor and ceiling, which lowers recall but not to nothing.
  EXPECT_GT(r.metrics.recall, 0.5);
  EXPECT_LT(r.metrics.recall, 1.0);
}

}  // namespace
}  // namespace atlasgs
