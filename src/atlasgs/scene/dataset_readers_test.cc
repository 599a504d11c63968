#include "atlasgs/scene/dataset_readers.h"

#include <gtest/gtest.h>

#include <chrono>

#include <cmath>
#include <fstream>
#include <limits>

#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

constexpr int kW = 16, kH = 12;

Rigid3 PoseOf(int i) {
  const double a = 0.3 * i;
  Eigen::Matrix3d r = Eigen::AngleAxisd(a, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  return {r, Eigen::Vector3d(0.1 * i, -0.2, 2.0)};
}

std::string ExpectErrorContaining(const std::function<void()>& fn, std::initializer_list<const char*> parts) {
  try {
    fn();
  } catch (const Error& e) {
    const std::string msg = e.what();
    for (const char* p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
    return msg;
  }
  ADD_FAILURE() << "no atlasgs::Error thrown";
  return "";
}

// A 3-frame AtlasGS-layout dataset with every prior kind. The normal prior of every pixel is
// `normal_cam`, encoded the reference's way (n = -(2 rgb - 1)).
void WriteTinyAtlasGS(const fs::path& root, const Eigen::Vector3d& normal_cam, bool binary = true) {
  ColmapModel m;
  m.cameras[1] = {1, "PINHOLE", kW, kH, {20.0, 21.0, 7.25, 6.5}};
  for (const char* d : {"images", "depths", "normals", "semantics"}) fs::create_directories(root / d);
  for (int i = 0; i < 3; ++i) {
    ColmapImage img;
    img.image_id = 10 + i;
    const Rigid3 pose = PoseOf(i);
    img.qvec = pose.QuaternionWxyz();
    img.tvec = pose.translation;
    img.camera_id = 1;
    char stem[16];
    snprintf(stem, sizeof(stem), "%06d", i);
    img.name = std::string(stem) + ".png";
    img.xys = {{3.5, 4.5}};
    img.point3D_ids = {1};
    m.images[img.image_id] = img;
    ImageU8 rgb{kW, kH, 3, std::vector<uint8_t>(kW * kH * 3)};
    for (size_t p = 0; p < rgb.pixels.size(); ++p) rgb.pixels[p] = static_cast<uint8_t>((p * 7 + i) % 256);
    WritePng(root / "images" / img.name, rgb);
    std::vector<float> depth(kW * kH, 2.5f + i);
    depth[0] = 25.f;  // beyond the 20 m validity cap
    WriteNpy(root / "depths" / (std::string(stem) + ".npy"), NpyArray::FromFloat({kH, kW}, depth.data()));
    ImageU8 nrm{kW, kH, 3, std::vector<uint8_t>(kW * kH * 3)};
    for (int p = 0; p < kW * kH; ++p)
      for (int c = 0; c < 3; ++c) nrm.pixels[p * 3 + c] = static_cast<uint8_t>(std::lround(255 * (1 - normal_cam[c]) / 2));
    WritePng(root / "normals" / (std::string(stem) + ".png"), nrm);
    std::vector<float> prob(kW * kH * 4, 0.f), conf(kW * kH, 0.8f);
    for (int p = 0; p < kW * kH; ++p) prob[p * 4 + (p % 4)] = 1.f;
    WriteNpz(root / "semantics" / (std::string(stem) + ".npz"),
             {{"probabilities", NpyArray::FromFloat({kH, kW, 4}, prob.data())},
              {"confidence", NpyArray::FromFloat({kH, kW}, conf.data())}});
  }
  ColmapPoint3D pt;
  pt.point3D_id = 1;
  pt.xyz = Eigen::Vector3d(0.1, 0.2, 0.3);
  pt.rgb = Eigen::Matrix<uint8_t, 3, 1>(10, 20, 30);
  pt.track = {{10, 0}, {12, 0}};
  m.points3D[1] = pt;
  if (binary) WriteColmapModelBinary(root / "sparse" / "0", m);
  else WriteColmapModelText(root / "sparse", m);
}

const Eigen::Vector3d kFacingNormal = Eigen::Vector3d(0.3, -0.2, -0.93).normalized();

TEST(AtlasGSReader, LoadsCamerasPriorsAndCloud) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  EXPECT_EQ(DetectLayout(root), DatasetLayout::kAtlasGS);
  Dataset ds = LoadDataset(root);
  ASSERT_EQ(ds.frames.size(), 3u);
  EXPECT_EQ(ds.frames[1].stem, "000001");
  const Frame& f = ds.frames[2];
  EXPECT_DOUBLE_EQ(f.camera.intrinsics.cx, 7.25);
  EXPECT_LT((f.camera.cam_from_world.Matrix() - PoseOf(2).Matrix()).norm(), 1e-12);
  EXPECT_EQ(f.Image().sizes(), (std::vector<int64_t>{kH, kW, 3}));
  EXPECT_NEAR(f.Image()[0][1][0].item<float>(), 23.f / 255.f, 1e-6);  // byte 3 of frame 2: (3*7+2)%256
  EXPECT_FLOAT_EQ(f.Depth()[0][0].item<float>(), 0.f);  // 25 m is outside (0, 20)
  EXPECT_FLOAT_EQ(f.DepthFar()[0][0].item<float>(), 1.f);  // ... and marked as beyond the cap, not as empty
  EXPECT_FLOAT_EQ(f.DepthFar()[5][5].item<float>(), 0.f);
  EXPECT_FLOAT_EQ(f.Depth()[5][5].item<float>(), 4.5f);
  // Decoded normals agree with the encoded ones up to 8-bit quantisation (~0.5/255 per channel).
  const auto n = f.Normal()[3][4];
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(n[c].item<float>(), kFacingNormal[c], 0.01);
  EXPECT_EQ(f.SemanticProb().sizes(), (std::vector<int64_t>{kH, kW, 4}));
  EXPECT_FLOAT_EQ(f.SemanticProb()[0][2][2].item<float>(), 1.f);
  EXPECT_FLOAT_EQ(f.SemanticConf()[1][1].item<float>(), 0.8f);
  ASSERT_EQ(ds.points.size(), 1u);
  EXPECT_EQ(ds.points.tracks[0], (std::vector<uint32_t>{0, 2}));
  EXPECT_NEAR(ds.points.rgb[0].y(), 20.f / 255.f, 1e-6);
}

TEST(AtlasGSReader, TextModelInSparseRootIsRead) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal, /*binary=*/false);
  Dataset ds = LoadDataset(root);
  EXPECT_EQ(ds.frames.size(), 3u);
  EXPECT_LT((ds.frames[1].camera.cam_from_world.Matrix() - PoseOf(1).Matrix()).norm(), 1e-12);
}

TEST(AtlasGSReader, NormalsFacingAwayAreFlipped) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, -kFacingNormal);
  Dataset ds = LoadDataset(root);
  const auto n = ds.frames[0].Normal()[6][8];
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(n[c].item<float>(), kFacingNormal[c], 0.01);
}

TEST(AtlasGSReader, DownscaleRescalesIntrinsicsAndPriorsConsistently) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  DatasetOptions opt;
  opt.resolution = 2;
  Dataset full = LoadDataset(root);
  Dataset half = LoadDataset(root, opt);
  const Frame& f = half.frames[0];
  EXPECT_EQ(f.camera.intrinsics.width, kW / 2);
  EXPECT_DOUBLE_EQ(f.camera.intrinsics.fx, 10.0);
  EXPECT_DOUBLE_EQ(f.camera.intrinsics.cx, 7.25 / 2);
  EXPECT_EQ(f.Image().sizes(), (std::vector<int64_t>{kH / 2, kW / 2, 3}));
  // Area averaging keeps the mean, up to the 8-bit storage of the result (1/510 per pixel).
  EXPECT_NEAR(f.Image().mean().item<float>(), full.frames[0].Image().mean().item<float>(), 1.0 / 510);
  EXPECT_EQ(f.Depth().sizes(), (std::vector<int64_t>{kH / 2, kW / 2}));
  EXPECT_FLOAT_EQ(f.Depth()[0][0].item<float>(), 2.5f);  // averages valid pixels only
  EXPECT_NEAR(f.Normal()[2][2].norm().item<float>(), 1.f, 1e-5);
  EXPECT_NEAR(f.SemanticProb()[1][1].sum().item<float>(), 1.f, 4.0 / 510);  // 4 classes held as 8-bit
}

TEST(AtlasGSReader, MissingImageNamesTheFile) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  fs::remove(root / "images" / "000001.png");
  ExpectErrorContaining([&] { LoadDataset(root); }, {"000001.png", "not found"});
}

TEST(AtlasGSReader, WrongPriorShapeNamesTheFile) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  std::vector<float> depth(kW * kH * 2, 1.f);
  WriteNpy(root / "depths" / "000002.npy", NpyArray::FromFloat({kH, kW, 2}, depth.data()));
  ExpectErrorContaining([&] { LoadDataset(root); }, {"depths/000002.npy", "shape (H, W)", "(12, 16, 2)"});
  WriteNpy(root / "depths" / "000002.npy", NpyArray::FromFloat({kW, kH}, depth.data()));
  ExpectErrorContaining([&] { LoadDataset(root); }, {"000002.npy", "12x16", "16x12"});
  std::vector<float> prob(kW * kH * 3, 0.3f);
  WriteNpy(root / "depths" / "000002.npy", NpyArray::FromFloat({kH, kW}, depth.data()));
  WriteNpz(root / "semantics" / "000000.npz", {{"probabilities", NpyArray::FromFloat({kH, kW, 3}, prob.data())}});
  ExpectErrorContaining([&] { LoadDataset(root); }, {"semantics/000000.npz", "(H, W, 4)"});
}

// NaN, infinite and negative depth-prior pixels become invalid (0), so no NaN reaches a loss.
TEST(AtlasGSReader, NonFiniteDepthPixelsBecomeInvalid) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  std::vector<float> depth(kW * kH, 1.5f);
  depth[0] = std::nanf("");
  depth[1] = std::numeric_limits<float>::infinity();
  depth[2] = -1.f;
  WriteNpy(root / "depths" / "000002.npy", NpyArray::FromFloat({kH, kW}, depth.data()));
  const Dataset ds = LoadDataset(root);
  const torch::Tensor d = ds.frames.at(2).Depth();
  ASSERT_EQ(ds.frames.at(2).stem, "000002");
  EXPECT_TRUE(torch::isfinite(d).all().item<bool>());
  EXPECT_EQ(d[0][0].item<float>(), 0.f);
  EXPECT_EQ(d[0][1].item<float>(), 0.f);
  EXPECT_EQ(d[0][2].item<float>(), 0.f);
  EXPECT_EQ(d[0][3].item<float>(), 1.5f);
  EXPECT_EQ((d > 0).sum().item<int64_t>(), kW * kH - 3);
}

TEST(AtlasGSReader, DistortedCameraModelAsksForUndistortion) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  ColmapModel m = ReadColmapModel(root / "sparse" / "0");
  m.cameras[1].model = "OPENCV";
  m.cameras[1].params = {20, 21, 7.25, 6.5, 0.01, 0, 0, 0};
  WriteColmapModelBinary(root / "sparse" / "0", m);
  ExpectErrorContaining([&] { LoadDataset(root); }, {"cameras.bin", "OPENCV", "image_undistorter"});
}

TEST(AtlasGSReader, TruncatedBinaryModelNamesTheFile) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  auto bytes = ReadFileBytes(root / "sparse" / "0" / "points3D.bin");
  bytes.resize(bytes.size() / 2);
  WriteFileBytesAtomic(root / "sparse" / "0" / "points3D.bin", bytes);
  ExpectErrorContaining([&] { LoadDataset(root); }, {"points3D.bin", "truncated"});
}

TEST(AtlasGSReader, LabelPngSemanticsAndStructureFile) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  fs::remove(root / "semantics" / "000000.npz");
  ImageU8 labels{kW, kH, 1, std::vector<uint8_t>(kW * kH, 1)};
  labels.pixels[0] = 255;
  WritePng(root / "semantics" / "000000.png", labels);
  std::ofstream(root / "sparse" / "0" / "structure_normal.txt") << "0 0 2 -1.5 1.2\n";
  Dataset ds = LoadDataset(root);
  const Frame& f = ds.frames[0];
  EXPECT_FLOAT_EQ(f.SemanticProb()[0][1][kFloor].item<float>(), 1.f);
  EXPECT_FLOAT_EQ(f.SemanticProb()[0][0][kOther].item<float>(), 1.f);  // void -> other
  EXPECT_NEAR(f.SemanticConf()[0][0].item<float>(), 0.1f, 1.0 / 510);  // held as 8-bit
  ASSERT_TRUE(ds.structure.has_value());
  EXPECT_DOUBLE_EQ(ds.structure->gravity_normal.z(), 1.0);
  EXPECT_DOUBLE_EQ(ds.structure->ceiling_offset, 1.2);
}

TEST(AtlasGSReader, SkyFromAFifthClassOrASkyMask) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  // Frame 0: label PNG with sky (4) in row 0; frame 1: 5-class npz with sky most probable in column 0;
  // frame 2: a sky/ mask (nonzero = sky) on pixel (1, 1); the other frames' files have no sky.
  fs::remove(root / "semantics" / "000000.npz");
  ImageU8 labels{kW, kH, 1, std::vector<uint8_t>(kW * kH, 0)};
  for (int x = 0; x < kW; ++x) labels.pixels[x] = 4;
  WritePng(root / "semantics" / "000000.png", labels);
  std::vector<float> prob(kW * kH * 5, 0.f), conf(kW * kH, 0.8f);
  for (int p = 0; p < kW * kH; ++p) {
    if (p % kW == 0) prob[p * 5 + 4] = 0.7f, prob[p * 5 + kFloor] = 0.3f;
    else prob[p * 5 + kWall] = 0.6f, prob[p * 5 + kOther] = 0.2f, prob[p * 5 + 4] = 0.2f;
  }
  WriteNpz(root / "semantics" / "000001.npz", {{"probabilities", NpyArray::FromFloat({kH, kW, 5}, prob.data())},
                                               {"confidence", NpyArray::FromFloat({kH, kW}, conf.data())}});
  fs::create_directories(root / "sky");
  ImageU8 sky{kW, kH, 1, std::vector<uint8_t>(kW * kH, 0)};
  sky.pixels[1 * kW + 1] = 255;
  WritePng(root / "sky" / "000002.png", sky);
  const Dataset ds = LoadDataset(root);
  EXPECT_EQ(ds.metadata["frames_with_sky"], 3);
  const Frame& f0 = ds.frames[0];
  ASSERT_TRUE(f0.HasSky());
  EXPECT_EQ(f0.Sky().sum().item<float>(), kW);
  EXPECT_EQ(f0.Sky()[0][3].item<float>(), 1.f);
  EXPECT_EQ(f0.SemanticProb().size(2), kNumSemanticClasses);
  EXPECT_EQ(f0.SemanticConf()[0][3].item<float>(), 0.f);  // no semantic loss on the sky
  EXPECT_EQ(f0.SemanticConf()[1][3].item<float>(), 1.f);
  const Frame& f1 = ds.frames[1];
  ASSERT_TRUE(f1.HasSky());
  EXPECT_EQ(f1.Sky().sum().item<float>(), kH);
  EXPECT_EQ(f1.Sky()[2][0].item<float>(), 1.f);
  EXPECT_FLOAT_EQ(f1.SemanticProb()[2][0][kFloor].item<float>(), 1.f);  // the 4 classes renormalised
  // Held as 8-bit: within 1/510.
  EXPECT_NEAR(f1.SemanticProb()[2][1][kWall].item<float>(), 0.75f, 1.0 / 510);
  EXPECT_FLOAT_EQ(f1.SemanticConf()[2][0].item<float>(), 0.f);
  EXPECT_NEAR(f1.SemanticConf()[2][1].item<float>(), 0.8f, 1.0 / 510);
  const Frame& f2 = ds.frames[2];
  ASSERT_TRUE(f2.HasSky());
  EXPECT_EQ(f2.Sky().sum().item<float>(), 1.f);
  EXPECT_EQ(f2.Sky()[1][1].item<float>(), 1.f);
  // A label outside 0..4 names the file.
  labels.pixels[0] = 5;
  WritePng(root / "semantics" / "000000.png", labels);
  ExpectErrorContaining([&] { LoadDataset(root); }, {"000000.png", "0..4"});
}

TEST(AtlasGSReader, MissingPriorsAreOptional) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  fs::remove_all(root / "normals");
  fs::remove(root / "depths" / "000001.npy");
  Dataset ds = LoadDataset(root);
  EXPECT_EQ(ds.NumWithNormal(), 0);
  EXPECT_EQ(ds.NumWithDepth(), 2);
  EXPECT_FALSE(ds.frames[1].HasDepth());
}

// Two poses for one image file, or two image files whose priors are one file: errors naming both.
TEST(AtlasGSReader, DuplicateImageNamesAndSharedStemsAreErrors) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  const fs::path sparse = root / "sparse" / "0";
  const ColmapModel good = ReadColmapModel(sparse);
  ColmapModel m = good;
  m.images.at(11).name = "000000.png";
  WriteColmapModelBinary(sparse, m);
  ExpectErrorContaining([&] { LoadDataset(root); }, {"sparse/0", "images 10 and 11 are both named '000000.png'"});
  m = good;
  m.images.at(11).name = "000000.jpg";
  fs::copy_file(root / "images" / "000001.png", root / "images" / "000000.jpg");
  WriteColmapModelBinary(sparse, m);
  ExpectErrorContaining([&] { LoadDataset(root); }, {"'000000.jpg' and '000000.png' share the stem '000000'"});
  // Without prior folders the stem names no file: a plain COLMAP scene may reuse it.
  for (const char* d : {"depths", "normals", "semantics"}) fs::remove_all(root / d);
  EXPECT_EQ(LoadDataset(root).frames.size(), 3u);
}

// A prior file named for no image, or a prior "folder" that is a file, is reported, not ignored silently.
TEST(AtlasGSReader, PriorFilesOfNoImageAreReported) {
  const auto root = MakeTestDir();
  WriteTinyAtlasGS(root, kFacingNormal);
  fs::rename(root / "depths" / "000001.npy", root / "depths" / "000009.npy");
  fs::remove_all(root / "normals");
  std::ofstream(root / "normals") << "not a folder";
  testing::internal::CaptureStderr();
  const Dataset ds = LoadDataset(root);
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_EQ(ds.NumWithDepth(), 2);
  EXPECT_NE(log.find((root / "depths").string() + ": 1 of 3 files match no image of the model (000009.npy)"),
            std::string::npos) << log;
  EXPECT_NE(log.find((root / "normals").string() + ": not a folder"), std::string::npos) << log;
  EXPECT_EQ(log.find("semantics"), std::string::npos) << log;
}

TEST(DatasetLayout, UnknownFolderIsAClearError) {
  const auto root = MakeTestDir();
  ExpectErrorContaining([&] { DetectLayout(root); }, {"unrecognised dataset layout"});
  ExpectErrorContaining([&] { DetectLayout(root / "nope"); }, {"not found"});
}

}  // namespace
}  // namespace atlasgs

namespace atlasgs {
namespace {

// Writes a MonoSDF-layout scene: world_mat_i = K4 * cam_from_world (K with MonoSDF's integer pixel
// centres), scale_mat_i a normalisation, *_rgb.png, *_depth.npy, *_normal.npy (n = 2x - 1).
void WriteTinyMonoSDF(const fs::path& root, const Intrinsics& k_file, int w, int h, int n) {
  fs::create_directories(root);
  std::map<std::string, NpyArray> cams;
  Eigen::Matrix4d scale = Eigen::Matrix4d::Identity();
  scale.topLeftCorner<3, 3>() *= 3.0;
  scale.topRightCorner<3, 1>() = Eigen::Vector3d(0.5, -1, 2);
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix4d K4 = Eigen::Matrix4d::Identity();
    K4.topLeftCorner<3, 3>() = k_file.K();
    Eigen::Matrix<double, 4, 4, Eigen::RowMajor> world = K4 * PoseOf(i).Matrix();
    Eigen::Matrix<double, 4, 4, Eigen::RowMajor> s = scale;
    cams["world_mat_" + std::to_string(i)] = NpyArray::FromDouble({4, 4}, world.data());
    cams["scale_mat_" + std::to_string(i)] = NpyArray::FromDouble({4, 4}, s.data());
    char stem[16];
    snprintf(stem, sizeof(stem), "%06d", i);
    WritePng(root / (std::string(stem) + "_rgb.png"), ImageU8{w, h, 3, std::vector<uint8_t>(w * h * 3, 128)});
    std::vector<float> depth(w * h, 0.5f);
    WriteNpy(root / (std::string(stem) + "_depth.npy"), NpyArray::FromFloat({h, w}, depth.data()));
    std::vector<float> normal(3 * w * h);
    for (int p = 0; p < w * h; ++p) {  // (3,H,W): camera-facing (0, 0, -1) -> x = (0.5, 0.5, 0)
      normal[p] = 0.5f;
      normal[w * h + p] = 0.5f;
      normal[2 * w * h + p] = 0.f;
    }
    WriteNpy(root / (std::string(stem) + "_normal.npy"), NpyArray::FromFloat({3, h, w}, normal.data()));
  }
  WriteNpz(root / "cameras.npz", cams);
}

TEST(MonoSDFReader, RecoversIntrinsicsAndPoses) {
  const auto root = MakeTestDir();
  const Intrinsics k_file{24, 20, 30.0, 31.0, 11.5, 9.25};
  WriteTinyMonoSDF(root, k_file, 24, 20, 4);
  EXPECT_EQ(DetectLayout(root), DatasetLayout::kMonoSDF);
  Dataset ds = LoadDataset(root);
  ASSERT_EQ(ds.frames.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    const Camera& c = ds.frames[i].camera;
    EXPECT_NEAR(c.intrinsics.fx, 30.0, 30.0 * 1e-9);
    EXPECT_NEAR(c.intrinsics.fy, 31.0, 31.0 * 1e-9);
    EXPECT_NEAR(c.intrinsics.cx, 12.0, 1e-9);  // +0.5: integer pixel centres -> atlasgs convention
    EXPECT_NEAR(c.intrinsics.cy, 9.75, 1e-9);
    EXPECT_LT((c.cam_from_world.Matrix() - PoseOf(i).Matrix()).norm(), 1e-9);
  }
  EXPECT_EQ(ds.metadata["depth_prior"], "relative");
  const auto n = ds.frames[0].Normal()[4][4];
  EXPECT_NEAR(n[2].item<float>(), -1.f, 1e-6);
  EXPECT_GT(ds.points.size(), 1000u);  // random cloud inside the scale_mat bound, seen by a camera
  for (const auto& p : ds.points.xyz) {
    const Eigen::Vector3d u = (p - Eigen::Vector3d(0.5, -1, 2)) / 3.0;
    EXPECT_LE(u.cwiseAbs().maxCoeff(), 1.0 + 1e-9);
  }
}

TEST(MonoSDFReader, ReplicaStyleUncroppedIntrinsicsAreCropped) {
  const auto root = MakeTestDir();
  // MonoSDF Replica: 1200x680 intrinsics (cx = 599.5, cy = 339.5 with integer centres), 384x384 images.
  const Intrinsics k_file{1200, 680, 600.0, 600.0, 599.5, 339.5};
  WriteTinyMonoSDF(root, k_file, 384, 384, 2);
  Dataset ds = LoadDataset(root);
  const Intrinsics& k = ds.frames[1].camera.intrinsics;
  EXPECT_NEAR(k.cx, 192.0, 1e-9);
  EXPECT_NEAR(k.cy, 192.0, 1e-9);
  EXPECT_NEAR(k.fx, 600.0 * 384 / 680, 1e-9);
}

TEST(MonoSDFReader, NonFiniteCameraMatrixNamesTheEntry) {
  const auto root = MakeTestDir();
  WriteTinyMonoSDF(root, Intrinsics{24, 20, 30.0, 31.0, 11.5, 9.25}, 24, 20, 2);
  auto cams = ReadNpz(root / "cameras.npz");
  std::vector<double> m = cams.at("world_mat_1").ToDouble();
  m[5] = std::numeric_limits<double>::quiet_NaN();
  cams["world_mat_1"] = NpyArray::FromDouble({4, 4}, m.data());
  WriteNpz(root / "cameras.npz", cams);
  ExpectErrorContaining([&] { LoadDataset(root); }, {"cameras.npz:world_mat_1", "NaN or infinite"});
}

// Cameras that see none of the scale_mat bound (here: the bound moved 1 km away) and no point cloud:
// an error naming cameras.npz, after at most 100k draws (the fuzz-found timeout drew 20M), not a
// silently empty cloud.
TEST(MonoSDFReader, BoundSeenByNoCameraIsAnErrorNotAHang) {
  const auto root = MakeTestDir();
  WriteTinyMonoSDF(root, Intrinsics{24, 20, 30.0, 31.0, 11.5, 9.25}, 24, 20, 2);
  auto cams = ReadNpz(root / "cameras.npz");
  Eigen::Matrix<double, 4, 4, Eigen::RowMajor> far = Eigen::Matrix4d::Identity();
  far(0, 3) = 1000;
  cams["scale_mat_0"] = NpyArray::FromDouble({4, 4}, far.data());
  WriteNpz(root / "cameras.npz", cams);
  const auto t0 = std::chrono::steady_clock::now();
  ExpectErrorContaining([&] { LoadDataset(root); }, {"cameras.npz", "no camera sees the scene bound"});
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
}

TEST(MonoSDFReader, CountMismatchIsAClearError) {
  const auto root = MakeTestDir();
  WriteTinyMonoSDF(root, Intrinsics{24, 20, 30.0, 31.0, 11.5, 9.25}, 24, 20, 2);
  WritePng(root / "000002_rgb.png", ImageU8{24, 20, 3, std::vector<uint8_t>(24 * 20 * 3, 1)});
  ExpectErrorContaining([&] { LoadDataset(root); }, {"cameras.npz", "2 world_mat_i", "3 *_rgb.png"});
}

}  // namespace
}  // namespace atlasgs
