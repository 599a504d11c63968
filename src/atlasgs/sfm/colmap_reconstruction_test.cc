// `atlasgs sfm` from photos alone and from photos with poses, on the procedural room of test_room.h.
#include "atlasgs/sfm/colmap_reconstruction.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>

#include "atlasgs/sfm/test_room.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;
using namespace sfm_testing;

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

TEST(SfmScene, OptionsAndBadInputsAreNamed) {
  SfmSceneOptions o;
  EXPECT_NO_THROW(o.Validate());
  o.camera_model = "FISHEYE";
  EXPECT_THROW_WITH(o.Validate(), "unknown camera model 'FISHEYE'");
  SfmSceneOptions no_tolerance, nan_filter, small_pair;
  no_tolerance.abs_pose_max_error = 0;
  EXPECT_THROW_WITH(no_tolerance.Validate(), "abs_pose_max_error must be > 0 px, got 0");
  nan_filter.filter_max_reproj_error = std::nan("");
  EXPECT_THROW_WITH(nan_filter.Validate(), "filter_max_reproj_error must be > 0 px");
  small_pair.init_min_num_inliers = 10;
  EXPECT_THROW_WITH(small_pair.Validate(), "init_min_num_inliers must be >= 15");
  const fs::path dir = MakeTestDir();
  const SfmSceneOptions defaults;
  EXPECT_THROW_WITH(BuildSceneFromPhotos(dir / "nope", dir / "scene", defaults), "nope: photo folder not found");
  fs::create_directories(dir / "two");
  for (const char* n : {"a.png", "b.JPG", "notes.txt"}) std::ofstream(dir / "two" / n) << "x";
  EXPECT_EQ(ListPhotos(dir / "two"), (std::vector<std::string>{"a.png", "b.JPG"}));
  EXPECT_THROW_WITH(BuildSceneFromPhotos(dir / "two", dir / "scene", defaults), "2 photos");
  std::ofstream(dir / "two" / "c.jpeg") << "x";
  fs::create_directories(dir / "taken" / "sparse");
  EXPECT_THROW_WITH(BuildSceneFromPhotos(dir / "two", dir / "taken", defaults), "already holds a scene");
  SfmSceneOptions no_colmap;
  no_colmap.colmap.colmap = "atlasgs-no-such-colmap";
  EXPECT_THROW_WITH(BuildSceneFromPhotos(dir / "two", dir / "scene", no_colmap), "./run setup");
}

// The mapper gets the acceptance thresholds of the options (a stand-in colmap records its
// arguments and, as the mapper, registers nothing: the error says so).
TEST(SfmScene, MapperGetsTheAcceptanceThresholds) {
  const fs::path dir = MakeTestDir();
  fs::create_directories(dir / "photos");
  for (const char* n : {"a.png", "b.png", "c.png"}) std::ofstream(dir / "photos" / n) << "x";
  const fs::path fake = dir / "fake colmap";
  std::ofstream(fake) << "#!/bin/sh\necho \"$*\" >> '" << (dir / "calls.txt").string() << "'\n"
                      << "[ \"$1\" = mapper ] && exit 1\nexit 0\n";
  fs::permissions(fake, fs::perms::owner_all);
  SfmSceneOptions options;
  options.colmap.colmap = fake.string();
  options.abs_pose_max_error = 3.5;
  options.filter_max_reproj_error = 1.5;
  options.init_min_num_inliers = 150;
  EXPECT_THROW_WITH(BuildSceneFromPhotos(dir / "photos", dir / "scene", options), "mapper registered 0 of 3 photos");
  std::ifstream calls(dir / "calls.txt");
  std::string line, mapper;
  while (std::getline(calls, line))
    if (line.rfind("mapper ", 0) == 0) mapper = line;
  ASSERT_FALSE(mapper.empty());
  for (const char* arg : {"--Mapper.abs_pose_max_error 3.5 ", "--Mapper.filter_max_reproj_error 1.5 ",
                          "--Mapper.init_min_num_inliers 150"})
    EXPECT_NE(mapper.find(arg), std::string::npos) << arg << " not in: " << mapper;
}

// Poses withheld: every view registers, and after a similarity alignment the centres and rotations
// match the truth.
TEST(SfmScene, RecoversThePosesOfARenderedRoom) {
  const fs::path dir = MakeTestDir();
  const int kViews = 24;
  const TestScene truth = WriteRoomImages(dir / "photos", kViews, /*two_cameras=*/false);
  SfmSceneOptions options;
  options.colmap.num_threads = 2;
  std::vector<std::string> stages;
  const SfmSceneResult r = BuildSceneFromPhotos(dir / "photos", dir / "scene", options,
                                                [&](const SfmStageProgress& p) {
                                                  if (p.finished) stages.push_back(p.stage);
                                                });
  EXPECT_EQ(stages, (std::vector<std::string>{"feature_extractor", "exhaustive_matcher", "mapper",
                                              "image_undistorter"}));
  EXPECT_EQ(r.num_photos, kViews);
  ASSERT_EQ(r.registered, kViews) << r.unregistered.size() << " unregistered";
  EXPECT_EQ(r.num_models, 1);
  // The scene: undistorted images and a PINHOLE model that the AtlasGS reader takes.
  const ColmapModel model = ReadColmapModel(dir / "scene/sparse/0");
  ASSERT_EQ(model.cameras.size(), 1u);
  const Intrinsics k = ColmapCameraToIntrinsics(model.cameras.begin()->second, "test");
  EXPECT_NEAR(k.fx, 180, 3);  // the rendered focal length (SIMPLE_RADIAL estimated, then undistorted)
  for (const auto& name : truth.names) EXPECT_TRUE(fs::exists(dir / "scene/images" / name)) << name;

  ColmapModel reference;
  for (int v = 0; v < kViews; ++v) {
    ColmapImage image;
    image.image_id = uint32_t(v + 1);
    image.name = truth.names[v];
    image.qvec = truth.cameras[v].cam_from_world.QuaternionWxyz();
    image.tvec = truth.cameras[v].cam_from_world.translation;
    reference.images[image.image_id] = image;
  }
  const PoseComparison c = ComparePoses(model, reference);
  EXPECT_EQ(c.matched, kViews);
  std::cout << "[ colmap   ] " << r.registered << "/" << kViews << " registered, " << r.stats.num_points
            << " points; after alignment: centres median " << 100 * c.MedianCentreError() << " cm, max "
            << 100 * c.MaxCentreError() << " cm; rotations median " << c.MedianRotationError() << " deg, max "
            << c.MaxRotationError() << " deg\n";
  EXPECT_LT(c.MedianCentreError(), 0.02);
  EXPECT_LT(c.MaxRotationError(), 1.0);
}

// A model moved by a known similarity compares as equal (scale recovered); one camera moved by 10 cm
// and turned by 2 degrees shows exactly that.
TEST(SfmScene, ComparePosesUndoesASimilarity) {
  ColmapModel reference, moved;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const double s = 2.5;
  const Eigen::Vector3d shift(4, -1, 0.5);
  const int kCameras = 40;  // many, so that the one moved camera pulls the least-squares fit little
  for (int v = 0; v < kCameras; ++v) {
    const Eigen::Vector3d centre(2 * std::cos(v), 2 * std::sin(v), 0.1 * v);
    Rigid3 world_from_cam{Eigen::AngleAxisd(0.4 * v, Eigen::Vector3d::UnitZ()).toRotationMatrix(), centre};
    ColmapImage image;
    image.image_id = uint32_t(v + 1);
    image.name = StrCat("v", v, ".png");
    Rigid3 pose = world_from_cam.Inverse();
    image.qvec = pose.QuaternionWxyz(), image.tvec = pose.translation;
    reference.images[image.image_id] = image;
    // The same camera in a frame where X' = s turn X + shift.
    Rigid3 moved_world_from_cam{turn * world_from_cam.rotation, s * (turn * centre) + shift};
    if (v == 3) {
      moved_world_from_cam.translation += s * (turn * Eigen::Vector3d(0.1, 0, 0));
      moved_world_from_cam.rotation = moved_world_from_cam.rotation *
                                      Eigen::AngleAxisd(2 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
    }
    pose = moved_world_from_cam.Inverse();
    image.qvec = pose.QuaternionWxyz(), image.tvec = pose.translation;
    moved.images[image.image_id] = image;
  }
  const PoseComparison same = ComparePoses(reference, reference);
  EXPECT_NEAR(same.scale, 1, 1e-9);
  EXPECT_LT(same.MaxCentreError(), 1e-9);
  EXPECT_LT(same.MaxRotationError(), 1e-5);
  const PoseComparison c = ComparePoses(moved, reference);
  EXPECT_EQ(c.matched, kCameras);
  EXPECT_NEAR(c.scale, 1 / s, 0.01);
  // The robust fit leaves the moved camera out: it shows its own 10 cm and 2 degrees, the others
  // none (a least-squares fit on all would spread ~2.5 mm over them).
  EXPECT_EQ(c.fitted, kCameras - 1);
  EXPECT_NEAR(c.centre_errors[3], 0.1, 1e-6);
  EXPECT_NEAR(c.rotation_errors[3], 2, 1e-4);
  for (int v = 0; v < kCameras; ++v) {
    if (v == 3) continue;
    EXPECT_LT(c.centre_errors[v], 1e-6) << v;
    EXPECT_LT(c.rotation_errors[v], 1e-4) << v;
  }
  // Five cameras thrown 1.5 m off (misregistered views) leave the fit of the others exact.
  ColmapModel thrown = moved;
  for (int v : {0, 7, 15, 22, 31}) {
    Rigid3 pose = thrown.images[uint32_t(v + 1)].CamFromWorld();
    Rigid3 world_from_cam = pose.Inverse();
    world_from_cam.translation += s * (turn * Eigen::Vector3d(0, 1.5, 0));
    pose = world_from_cam.Inverse();
    thrown.images[uint32_t(v + 1)].tvec = pose.translation;
  }
  const PoseComparison t = ComparePoses(thrown, reference);
  EXPECT_EQ(t.fitted, kCameras - 6);
  for (int v : {0, 7, 15, 22, 31}) EXPECT_NEAR(t.centre_errors[v], 1.5, 1e-6) << v;
  EXPECT_LT(t.MedianCentreError(), 1e-6);
  ColmapModel few;
  few.images[1] = reference.images[1];
  EXPECT_THROW_WITH(ComparePoses(few, reference), "only 1 images");
}

// With the poses given, the photos are triangulated at them: the points lie on the room.
TEST(SfmScene, TriangulatesAtGivenPoses) {
  const fs::path dir = MakeTestDir();
  const int kViews = 12;
  const TestScene truth = WriteRoomImages(dir / "photos", kViews, /*two_cameras=*/true);
  ColmapModel poses;
  for (int v = 0; v < kViews; ++v) {
    const Intrinsics& k = truth.cameras[v].intrinsics;
    const uint32_t cam_id = uint32_t(v % 2 + 1);
    poses.cameras[cam_id] = {cam_id, "PINHOLE", uint64_t(k.width), uint64_t(k.height), {k.fx, k.fy, k.cx, k.cy}};
    ColmapImage image;
    image.image_id = uint32_t(v + 1);
    image.camera_id = cam_id;
    image.name = truth.names[v];
    image.qvec = truth.cameras[v].cam_from_world.QuaternionWxyz();
    image.tvec = truth.cameras[v].cam_from_world.translation;
    poses.images[image.image_id] = image;
  }
  WriteColmapModelText(dir / "poses", poses);
  SfmSceneOptions options;
  options.colmap.num_threads = 2;
  options.poses = dir / "poses";
  const SfmSceneResult r = BuildSceneFromPhotos(dir / "photos", dir / "scene", options);
  EXPECT_EQ(r.registered, kViews);
  ASSERT_GE(r.stats.num_points, 200);
  std::vector<double> d;
  for (const auto& [id, p] : r.model.points3D) d.push_back(DistanceToRoom(p.xyz));
  std::cout << "[ colmap   ] at given poses: " << r.stats.num_points << " points, median distance to the room "
            << 100 * Median(d) << " cm\n";
  EXPECT_LT(Median(d), 0.02);
  EXPECT_TRUE(fs::exists(dir / "scene/images" / truth.names[0]));
  EXPECT_EQ(ReadColmapModel(dir / "scene/sparse/0").images.size(), size_t(kViews));

  // A photo the poses do not hold is named.
  std::ofstream(dir / "photos" / "extra.png") << "x";
  EXPECT_THROW_WITH(BuildSceneFromPhotos(dir / "photos", dir / "scene2", options), "extra.png");
}

}  // namespace
}  // namespace atlasgs
