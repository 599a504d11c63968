// The COLMAP driver end to end on a procedural room rendered here by an exact box ray caster. The
// synth module sits above sfm and cannot be linked; a box also gives the exact surface distance.
#include "atlasgs/sfm/colmap_triangulation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>

#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

// The room: an axis-aligned box, z up.
const Eigen::Vector3d kRoomMin(-2.0, -1.5, 0.0);
const Eigen::Vector3d kRoomMax(2.0, 1.5, 2.5);

// Distance of a point to the room's surface (the box boundary), inside or outside.
double DistanceToRoom(const Eigen::Vector3d& p) {
  const Eigen::Vector3d centre = 0.5 * (kRoomMin + kRoomMax), half = 0.5 * (kRoomMax - kRoomMin);
  const Eigen::Vector3d q = (p - centre).cwiseAbs() - half;
  return std::abs(q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0));
}

double Hash(int64_t x, int64_t y, int64_t seed) {
  uint64_t h = static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull ^ static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4Full ^
               static_cast<uint64_t>(seed) * 0x165667B19E3779F9ull;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return static_cast<double>(h >> 11) / static_cast<double>(1ull << 53);
}

// Smooth value noise in [0, 1] on a lattice of cell size 1.
double ValueNoise(double u, double v, int64_t seed) {
  const double fu = std::floor(u), fv = std::floor(v);
  const int64_t iu = static_cast<int64_t>(fu), iv = static_cast<int64_t>(fv);
  auto smooth = [](double t) { return t * t * (3 - 2 * t); };
  const double su = smooth(u - fu), sv = smooth(v - fv);
  const double a = Hash(iu, iv, seed), b = Hash(iu + 1, iv, seed), c = Hash(iu, iv + 1, seed),
               d = Hash(iu + 1, iv + 1, seed);
  return (a * (1 - su) + b * su) * (1 - sv) + (c * (1 - su) + d * su) * sv;
}

// Grey level of face `face` at its 2D coordinates (u, v) in metres: multi-scale blobs that SIFT finds.
double Albedo(int face, double u, double v) {
  double n = 0;
  double weight = 0.5;
  for (double cell : {0.35, 0.14, 0.06}) {
    n += weight * ValueNoise(u / cell, v / cell, 7 * face + static_cast<int64_t>(cell * 100));
    weight *= 0.6;
  }
  n /= 0.5 + 0.3 + 0.18;
  return std::clamp(0.5 + 2.0 * (n - 0.5), 0.0, 1.0);
}

// Colour where the ray from `eye` (inside the room) along `dir` leaves the box.
Eigen::Vector3d Shade(const Eigen::Vector3d& eye, const Eigen::Vector3d& dir) {
  double t_exit = 1e30;
  int axis = 0;
  bool at_max = false;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12) continue;
    const double bound = dir[a] > 0 ? kRoomMax[a] : kRoomMin[a];
    const double t = (bound - eye[a]) / dir[a];
    if (t < t_exit) t_exit = t, axis = a, at_max = dir[a] > 0;
  }
  const Eigen::Vector3d p = eye + t_exit * dir;
  const int face = 2 * axis + (at_max ? 1 : 0);
  const double g = Albedo(face, p[(axis + 1) % 3], p[(axis + 2) % 3]);
  // A tint per face so that the faces differ in colour too.
  const Eigen::Vector3d tint(0.8 + 0.04 * face, 0.9, 1.0 - 0.04 * face);
  return g * tint;
}

Camera LookAt(const Intrinsics& k, const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d forward = (target - eye).normalized();
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Camera camera;
  camera.intrinsics = k;
  camera.cam_from_world.rotation.row(0) = right;
  camera.cam_from_world.rotation.row(1) = down;
  camera.cam_from_world.rotation.row(2) = forward;
  camera.cam_from_world.translation = -(camera.cam_from_world.rotation * eye);
  return camera;
}

// 3 x 3 rays per pixel (COLMAP pixel convention: pixel (i, j) spans [i, i+1] x [j, j+1]).
ImageU8 Render(const Camera& camera) {
  const Intrinsics& k = camera.intrinsics;
  ImageU8 image{k.width, k.height, 3, std::vector<uint8_t>(static_cast<size_t>(k.width) * k.height * 3)};
  const Eigen::Vector3d eye = camera.Center();
  for (int y = 0; y < k.height; ++y) {
    for (int x = 0; x < k.width; ++x) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int sy = 0; sy < 3; ++sy)
        for (int sx = 0; sx < 3; ++sx)
          sum += Shade(eye, camera.RayDirectionInWorld(x + (sx + 0.5) / 3, y + (sy + 0.5) / 3));
      for (int c = 0; c < 3; ++c)
        image.at(x, y, c) = static_cast<uint8_t>(std::lround(std::clamp(sum[c] / 9, 0.0, 1.0) * 255));
    }
  }
  return image;
}

struct TestScene {
  std::vector<std::string> names;
  std::vector<Camera> cameras;
};

// `n` views from an ellipse inside the room, looking across it, alternately up, level and down.
// Odd views use a second camera (other focal length and principal point).
TestScene WriteRoomImages(const fs::path& image_dir, int n) {
  const Intrinsics even{256, 192, 180, 180, 128, 96};
  const Intrinsics odd{256, 192, 195, 193, 124.5, 99.25};
  fs::create_directories(image_dir);
  TestScene scene;
  for (int v = 0; v < n; ++v) {
    const double a = 2 * M_PI * v / n;
    const Eigen::Vector3d eye(1.2 * std::cos(a), 0.8 * std::sin(a), 1.2 + 0.2 * std::sin(2 * a));
    const Eigen::Vector3d target(-1.0 * std::cos(a + 0.4), -0.7 * std::sin(a + 0.4), 1.25 + 0.7 * (v % 3 - 1));
    scene.cameras.push_back(LookAt(v % 2 ? odd : even, eye, target));
    scene.names.push_back(StrCat("view_", v < 10 ? "0" : "", v, ".png"));
    WritePng(image_dir / scene.names.back(), Render(scene.cameras.back()));
  }
  return scene;
}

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
