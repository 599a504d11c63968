#include "atlasgs/train/sky.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

// A camera looking along world +x (turned by `yaw` about +z, pitched up by `pitch`), no roll.
Camera LevelCamera(int w, int h, double yaw = 0, double pitch = 0) {
  Camera c;
  c.intrinsics = Intrinsics{w, h, 0.8 * w, 0.8 * w, w / 2.0, h / 2.0};
  Eigen::Matrix3d world_from_cam;
  world_from_cam.col(0) = Eigen::Vector3d(0, -1, 0);  // image x
  world_from_cam.col(1) = Eigen::Vector3d(0, 0, -1);  // image y (down)
  world_from_cam.col(2) = Eigen::Vector3d(1, 0, 0);   // viewing direction
  world_from_cam = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                   Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitY()).toRotationMatrix() * world_from_cam;
  c.cam_from_world.rotation = world_from_cam.transpose();
  c.cam_from_world.translation = Eigen::Vector3d(0.3, -0.2, 1.0);
  return c;
}

Frame FrameWithCamera(const Camera& c) {
  Frame f;
  f.camera = c;
  return f;
}

TEST(Sky, PixelRaysAreTheCameraRaysThroughPixelCentres) {
  const Camera c = LevelCamera(16, 12);
  const torch::Tensor d = PixelRayDirections(c);
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{12, 16, 3}));
  for (auto [x, y] : {std::pair{0, 0}, {15, 11}, {7, 3}}) {
    const Eigen::Vector3d e = c.RayDirectionInWorld(x + 0.5, y + 0.5).normalized();
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(d[y][x][k].item<float>(), e[k], 1e-6);
  }
  EXPECT_LT((CameraUp({FrameWithCamera(c)}) - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  // Cameras all pitched up by 25 deg: their mean image up leans, the plane of their x axes does not.
  std::vector<Frame> pitched;
  for (double yaw : {0.0, 0.5, 2.0, 4.0}) pitched.push_back(FrameWithCamera(LevelCamera(16, 12, yaw, 25 * M_PI / 180)));
  EXPECT_LT((CameraUp(pitched) - Eigen::Vector3d::UnitZ()).norm(), 1e-9);
}

TEST(Sky, ShBasisIsOrthonormalOnTheSphere) {
  // Fibonacci sphere: (4 pi / N) sum Y_i Y_j approximates the integral, delta_ij.
  const int n = 20000;
  torch::Tensor dirs = torch::empty({n, 1, 3});
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (2.0 * i + 1) / n, r = std::sqrt(1 - z * z), phi = i * M_PI * (3 - std::sqrt(5.0));
    dirs[i][0] = torch::tensor({r * std::cos(phi), r * std::sin(phi), z});
  }
  const torch::Tensor y = ShBasisDegree2(dirs).reshape({n, 9}).to(torch::kFloat64);
  const torch::Tensor gram = torch::matmul(y.transpose(0, 1), y) * (4 * M_PI / n);
  EXPECT_LT((gram - torch::eye(9, torch::kFloat64)).abs().max().item<double>(), 2e-3);
}

TEST(Sky, DetectedSkyIsTheBorderReachingDepthHolesAboveTheHorizon) {
  const int w = 40, h = 30;
  Frame f;
  f.camera = LevelCamera(w, h);
  torch::Tensor depth = torch::full({h, w}, 5.0f);
  depth.slice(0, 0, 6).fill_(0);                            // rows 0-5: sky reaching the top border
  depth.slice(0, 8, 11).slice(1, 10, 20).fill_(0);          // an inner hole above the horizon
  depth.slice(0, 22, 30).slice(1, 0, 5).fill_(0);           // a border hole below the horizon
  depth.slice(0, 6, 21).slice(1, 38, 40).fill_(0);          // sky reaching below the horizon (row 15)
  f.SetDepth(depth);
  torch::Tensor prob = torch::zeros({h, w, kNumSemanticClasses}), conf = torch::full({h, w}, 0.1f);
  prob.select(-1, kOther).fill_(1);
  prob.slice(0, 0, 2).slice(1, 30, 40).zero_();   // a floor-labelled patch in the sky
  prob.slice(0, 0, 2).slice(1, 30, 40).select(-1, kFloor).fill_(1);
  conf.slice(0, 0, 2).slice(1, 30, 40).fill_(0.9f);
  f.SetSemantics(prob, conf);
  torch::Tensor far = torch::zeros({h, w});
  far.slice(0, 0, 6).slice(1, 0, 5).fill_(1);        // a surface beyond the depth cap
  f.SetDepthFar(far);
  SkyOptions o;
  const torch::Tensor sky = DetectSky(f, CameraUp({f}), o);
  EXPECT_EQ(sky.sum().item<float>(), 6 * w - 2 * 10 - 6 * 5 + 15 * 2);
  EXPECT_EQ(sky[20][39].item<float>(), 1.f);
  EXPECT_EQ(sky[3][2].item<float>(), 0.f);    // beyond the cap, not sky
  EXPECT_EQ(sky[3][5].item<float>(), 1.f);
  EXPECT_EQ(sky[9][15].item<float>(), 0.f);   // not connected to the border
  EXPECT_EQ(sky[25][2].item<float>(), 0.f);   // below the horizon
  EXPECT_EQ(sky[0][35].item<float>(), 0.f);   // labelled floor
  // Too small a sky is noise.
  o.min_fraction = 0.5;
  EXPECT_EQ(DetectSky(f, CameraUp({f}), o).sum().item<float>(), 0.f);
  // Without a depth prior nothing is detected.
  f.SetDepth(torch::Tensor());
  EXPECT_EQ(DetectSky(f, CameraUp({f}), SkyOptions{}).sum().item<float>(), 0.f);
}

TEST(Sky, SurfelsOverSkyAreThoseProjectingOntoSkyPixels) {
  const Camera c = LevelCamera(40, 30);
  torch::Tensor sky = torch::zeros({30, 40});
  sky.slice(0, 0, 10).fill_(1);
  const Eigen::Vector3d centre = c.Center();
  auto at = [&](double x, double y, double depth) {
    const Eigen::Vector3d p = centre + depth * c.RayDirectionInWorld(x, y);
    return torch::tensor({p.x(), p.y(), p.z()}, torch::kFloat32);
  };
  const torch::Tensor means = torch::stack({at(5.5, 2.5, 10), at(5.5, 20.5, 10), at(100, 2, 10),
                                            torch::tensor({-5.0f, 0.0f, 1.0f})});  // sky, ground, outside, behind
  const torch::Tensor over = SurfelsOverSky(means, c, sky);
  EXPECT_TRUE(over[0].item<bool>());
  EXPECT_FALSE(over[1].item<bool>());
  EXPECT_FALSE(over[2].item<bool>());
  EXPECT_FALSE(over[3].item<bool>());
}

// Mean rendered opacity over the sky pixels of the training views.
double SkyOpacity(const Trainer& t, const Dataset& ds, const std::vector<torch::Tensor>& masks) {
  torch::NoGradGuard g;
  double sum = 0, n = 0;
  for (int v : t.train_views()) {
    const Frame& f = ds.frames[v];
    const torch::Tensor& sky = masks[v];
    if (!sky.defined()) continue;
    const ViewMaps m = RenderView(t.model().DecodeForView(f.camera), f.camera, t.raster_settings());
    sum += (m.alpha * sky).sum().item<double>();
    n += sky.sum().item<double>();
  }
  return sum / n;
}

TEST(Sky, SynthStreetSkyIsDetectedAndKeptEmpty) {
  const fs::path d = MakeTestDir() / "street";
  GenerateDataset(SmallSceneOptions(SynthSceneType::kStreet), d);
  const Dataset ds = LoadDataset(d);
  // The synth street's priors mark the sky only by a missing depth and a void label: detected.
  TrainOptions o = PresetOptions("test");
  o.num_threads = 1;  // one reduction order: the same figures on every run
  Trainer with_sky(o, ds);
  ASSERT_TRUE(with_sky.sky().active()) << with_sky.sky().Summary();
  // Against the GT: the detected sky is where the GT depth is empty (the scene's sky).
  double hit = 0, detected = 0, truth = 0;
  for (size_t i = 0; i < ds.frames.size(); ++i) {
    const torch::Tensor& sky = with_sky.sky_masks()[i];
    ASSERT_TRUE(sky.defined()) << ds.frames[i].name;
    const NpyArray gt = ReadNpy(d / "gt" / "depth" / (ds.frames[i].stem + ".npy"));
    std::vector<float> v = gt.ToFloat();
    const torch::Tensor empty = (torch::from_blob(v.data(), {gt.shape[0], gt.shape[1]}) <= 0).to(torch::kFloat32);
    hit += (sky * empty).sum().item<double>();
    detected += sky.sum().item<double>();
    truth += empty.sum().item<double>();
  }
  std::cout << "detected sky: precision " << hit / detected << ", recall " << hit / truth << "\n";
  EXPECT_GT(hit / detected, 0.98);
  EXPECT_GT(hit / truth, 0.9);

  with_sky.Initialize();
  while (!with_sky.Done()) with_sky.Step();
  o.sky.enabled = false;
  Trainer without(o, ds);
  without.Initialize();
  while (!without.Done()) without.Step();
  const auto& masks = with_sky.sky_masks();
  const double on = SkyOpacity(with_sky, ds, masks), off = SkyOpacity(without, ds, masks);
  std::cout << "mean opacity over the sky: " << on << " with the sky term, " << off << " without\n";
  EXPECT_LT(on, 0.05);
  EXPECT_LT(on, 0.5 * off);
}

}  // namespace
}  // namespace atlasgs
