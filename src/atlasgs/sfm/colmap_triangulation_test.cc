// The COLMAP driver end to end on the procedural room of test_room.h.
#include "atlasgs/sfm/colmap_triangulation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>

#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/sfm/test_room.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

using namespace sfm_testing;

TEST(ColmapTriangulation, OptionsValidate) {
  ColmapRunOptions ok;
  EXPECT_NO_THROW(ok.Validate());
  auto bad = [](auto change) {
    ColmapRunOptions o;
    change(o);
    return o;
  };
  EXPECT_THROW(bad([](auto& o) { o.colmap = ""; }).Validate(), Error);
  EXPECT_THROW(bad([](auto& o) { o.num_threads = 0; }).Validate(), Error);
  EXPECT_THROW(bad([](auto& o) { o.sequential_overlap = 0; }).Validate(), Error);
  EXPECT_THROW(bad([](auto& o) { o.max_image_size = 0; }).Validate(), Error);
  EXPECT_THROW(bad([](auto& o) { o.max_num_features = 0; }).Validate(), Error);
  EXPECT_EQ(ParseSfmMatcher("sequential"), SfmMatcher::kSequential);
  EXPECT_EQ(ParseSfmMatcher(ToString(SfmMatcher::kExhaustive)), SfmMatcher::kExhaustive);
  EXPECT_THROW(ParseSfmMatcher("vocab_tree"), Error);
}

// Two small images and their cameras, for the failure tests (no COLMAP needed).
TestScene TwoViews(const fs::path& image_dir) {
  fs::create_directories(image_dir);
  const Intrinsics k{32, 24, 30, 30, 16, 12};
  TestScene scene;
  for (int v = 0; v < 2; ++v) {
    scene.names.push_back(StrCat("v", v, ".png"));
    scene.cameras.push_back(LookAt(k, Eigen::Vector3d(0.1 * v, 0, 1), Eigen::Vector3d(2, 0, 1)));
    WritePng(image_dir / scene.names.back(), ImageU8{32, 24, 3, std::vector<uint8_t>(32 * 24 * 3, 128)});
  }
  return scene;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ColmapTriangulation, MissingColmapAsksForSetup) {
  const fs::path dir = MakeTestDir();
  const TestScene s = TwoViews(dir / "images");
  ColmapRunOptions options;
  options.colmap = "atlasgs-no-such-colmap";
  const std::string error =
      ErrorOf([&] { TriangulateKnownPoses(dir / "images", s.names, s.cameras, dir / "work", options); });
  EXPECT_NE(error.find("atlasgs-no-such-colmap"), std::string::npos) << error;
  EXPECT_NE(error.find("./run setup"), std::string::npos) << error;
}

TEST(ColmapTriangulation, BadInputsAreNamed) {
  const fs::path dir = MakeTestDir();
  TestScene s = TwoViews(dir / "images");
  const ColmapRunOptions options;
  auto error = [&](const TestScene& scene) {
    return ErrorOf([&] { TriangulateKnownPoses(dir / "images", scene.names, scene.cameras, dir / "work", options); });
  };
  TestScene missing = s;
  missing.names[1] = "absent.png";
  EXPECT_NE(error(missing).find("absent.png"), std::string::npos);
  TestScene twice = s;
  twice.names[1] = twice.names[0];
  EXPECT_NE(error(twice).find("twice"), std::string::npos);
  TestScene uneven = s;
  uneven.cameras.pop_back();
  EXPECT_NE(error(uneven).find("2 image names but 1 cameras"), std::string::npos);
}

// A stand-in colmap that fails: the error names the stage, the exit status and the log's last lines.
TEST(ColmapTriangulation, FailingStageReportsStatusAndLogTail) {
  const fs::path dir = MakeTestDir();
  const TestScene s = TwoViews(dir / "images");
  const fs::path fake = dir / "fake colmap";
  {
    std::ofstream out(fake);
    out << "#!/bin/sh\necho \"args: $*\"\ni=1\nwhile [ $i -le 30 ]; do echo \"log line $i\"; i=$((i+1)); done\n"
        << "echo 'fatal: no features' >&2\nexit 7\n";
  }
  fs::permissions(fake, fs::perms::owner_all);
  ColmapRunOptions options;
  options.colmap = fake.string();
  std::vector<std::string> events;
  const std::string error = ErrorOf([&] {
    TriangulateKnownPoses(dir / "images", s.names, s.cameras, dir / "work", options,
                          [&](const SfmStageProgress& p) {
                            events.push_back(p.stage + (p.finished ? " done" : " start"));
                          });
  });
  EXPECT_NE(error.find("'feature_extractor'"), std::string::npos) << error;
  EXPECT_NE(error.find("exit status 7"), std::string::npos) << error;
  EXPECT_NE(error.find("fatal: no features"), std::string::npos) << error;
  EXPECT_NE(error.find("log line 30"), std::string::npos) << error;
  EXPECT_NE(error.find("log line 17"), std::string::npos) << error;  // 14 + the stderr line = 15
  EXPECT_EQ(error.find("log line 16"), std::string::npos) << error;
  EXPECT_EQ(events, std::vector<std::string>{"feature_extractor start"});
  const fs::path log = dir / "work" / "logs" / "feature_extractor.log";
  ASSERT_TRUE(fs::exists(log));
  std::ifstream in(log);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first.rfind("args: feature_extractor --log_to_stderr 1 --database_path", 0), 0u) << first;
}

// The real COLMAP on the rendered room: most views get points, the points lie on the walls, floor and
// ceiling, the poses and intrinsics come back unchanged.
TEST(ColmapTriangulation, TriangulatesRenderedRoomWithFixedPoses) {
  const fs::path dir = MakeTestDir();
  const int kViews = 16;
  const TestScene s = WriteRoomImages(dir / "images", kViews);
  ColmapRunOptions options;
  options.num_threads = 2;
  std::vector<std::string> events;
  // A space in the work folder: the paths reach COLMAP as arguments, never through a shell.
  const fs::path work = dir / "work dir";
  const ColmapModel model = TriangulateKnownPoses(dir / "images", s.names, s.cameras, work, options,
                                                  [&](const SfmStageProgress& p) {
                                                    if (p.finished) events.push_back(p.stage);
                                                  });
  EXPECT_EQ(events, (std::vector<std::string>{"feature_extractor_1", "feature_extractor_2", "exhaustive_matcher",
                                              "input_model", "point_triangulator"}));
  for (const auto& stage : {"feature_extractor_1", "feature_extractor_2", "exhaustive_matcher", "point_triangulator"})
    EXPECT_TRUE(fs::file_size(work / "logs" / (std::string(stage) + ".log")) > 0) << stage;

  ASSERT_EQ(model.images.size(), static_cast<size_t>(kViews));
  EXPECT_EQ(model.cameras.size(), 2u);
  int views_with_points = 0;
  for (int v = 0; v < kViews; ++v) {
    const auto it = std::find_if(model.images.begin(), model.images.end(),
                                 [&](const auto& kv) { return kv.second.name == s.names[v]; });
    ASSERT_NE(it, model.images.end()) << s.names[v];
    const ColmapImage& image = it->second;
    const Rigid3 pose = image.CamFromWorld();
    EXPECT_LT((pose.rotation - s.cameras[v].cam_from_world.rotation).cwiseAbs().maxCoeff(), 1e-9) << s.names[v];
    EXPECT_LT((pose.translation - s.cameras[v].cam_from_world.translation).cwiseAbs().maxCoeff(), 1e-9) << s.names[v];
    const Intrinsics k = ColmapCameraToIntrinsics(model.cameras.at(image.camera_id), "test");
    const Intrinsics& want = s.cameras[v].intrinsics;
    EXPECT_TRUE(k.width == want.width && k.height == want.height && k.fx == want.fx && k.fy == want.fy &&
                k.cx == want.cx && k.cy == want.cy)
        << s.names[v];
    const auto observed = std::count_if(image.point3D_ids.begin(), image.point3D_ids.end(), [](int64_t p) { return p >= 0; });
    if (observed >= 20) ++views_with_points;
  }
  EXPECT_GE(views_with_points, kViews * 3 / 4);

  const SfmModelStats stats = ComputeSfmModelStats(model);
  EXPECT_GE(stats.num_points, 300);
  EXPECT_GE(stats.mean_track_length, 2.0);
  std::vector<double> distances;
  for (const auto& [id, point] : model.points3D) distances.push_back(DistanceToRoom(point.xyz));
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  const double median = distances[distances.size() / 2];
  EXPECT_LT(median, 0.02) << stats.num_points << " points";
  std::cout << "[ colmap   ] " << stats.num_points << " points, mean track " << stats.mean_track_length
            << ", median distance to the room " << median * 100 << " cm, " << views_with_points << "/" << kViews
            << " views with >= 20 points\n";
}

}  // namespace
}  // namespace atlasgs
