#include "atlasgs/capture/scannetpp_import.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "atlasgs/capture/capture_testing.h"
#include "atlasgs/capture/undistort.h"
#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/median.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;
using capture_testing::RoomDepth;

// The normalised pinhole coordinates whose ray lands on distorted pixel `pixel` (Newton on Distort,
// numerically differentiated), the inverse the undistortion never needs but the renders here do.
Eigen::Vector2d Undistort(const DistortedCamera& c, const Eigen::Vector2d& pixel) {
  Eigen::Vector2d xy((pixel.x() - c.cx) / c.fx, (pixel.y() - c.cy) / c.fy);
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector2d r = c.Distort(xy) - pixel;
    if (r.norm() < 1e-10) break;
    Eigen::Matrix2d j;
    const double h = 1e-7;
    j.col(0) = (c.Distort(xy + Eigen::Vector2d(h, 0)) - c.Distort(xy)) / h;
    j.col(1) = (c.Distort(xy + Eigen::Vector2d(0, h)) - c.Distort(xy)) / h;
    xy -= j.inverse() * r;
  }
  return xy;
}

// The room seen through a distorted camera (3 x 3 rays per pixel).
ImageU8 RenderDistorted(const DistortedCamera& c, const Rigid3& cam_from_world) {
  ImageU8 img{c.width, c.height, 3, std::vector<uint8_t>(static_cast<size_t>(c.width) * c.height * 3)};
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int s = 0; s < 9; ++s) {
        const Eigen::Vector2d xy = Undistort(c, {x + (s % 3 + 0.5) / 3, y + (s / 3 + 0.5) / 3});
        sum += sfm_testing::Shade(world_from_cam.translation, world_from_cam.rotation * Eigen::Vector3d(xy.x(), xy.y(), 1));
      }
      for (int k = 0; k < 3; ++k) img.at(x, y, k) = static_cast<uint8_t>(std::lround(std::clamp(sum[k] / 9, 0.0, 1.0) * 255));
    }
  return img;
}

double MeanAbsDiff(const ImageU8& a, const ImageU8& b) {
  double s = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) s += std::abs(int(a.pixels[i]) - int(b.pixels[i]));
  return s / a.pixels.size();
}

void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

struct Device {
  ColmapCamera camera;
  std::vector<Camera> pinhole;  // the GT pinhole cameras of the undistorted images
};

// A ScanNet++ device folder: its COLMAP text model (one distorted camera, 4 views, points on the room
// with tracks), its images, and for the iPhone its millimetre depth maps at half the colour size.
Device WriteDevice(const fs::path& scene, const std::string& device, const ColmapCamera& camera) {
  Device d{camera, {}};
  const DistortedCamera dc = DistortedCamera::FromColmap(camera, "test");
  const Intrinsics k = UndistortedIntrinsics(dc);
  ColmapModel m;
  m.cameras[1] = camera;
  for (int v = 0; v < 4; ++v) {
    const double a = 2 * M_PI * v / 4 + 0.3;
    const Camera cam = sfm_testing::LookAt(k, {0.9 * std::cos(a), 0.6 * std::sin(a), 1.3},
                                           {-std::cos(a + 0.4), -0.7 * std::sin(a + 0.4), 1.1 + 0.3 * (v % 2)});
    d.pinhole.push_back(cam);
    ColmapImage im;
    im.image_id = v + 1;
    im.camera_id = 1;
    im.name = device == "dslr" ? StrCat("DSC0000", v, ".JPG") : StrCat("frame_00000", v, ".jpg");
    im.qvec = cam.cam_from_world.QuaternionWxyz();
    im.tvec = cam.cam_from_world.translation;
    m.images[im.image_id] = im;
    const ImageU8 img = RenderDistorted(dc, cam.cam_from_world);
    const fs::path dir = scene / device / (device == "dslr" ? "resized_images" : "rgb");
    fs::create_directories(dir);
    WriteFileBytesAtomic(dir / im.name, EncodeJpeg(img, 98));
    if (device == "iphone") {
      std::vector<uint16_t> mm(static_cast<size_t>(dc.width / 2) * (dc.height / 2));
      for (int y = 0; y < dc.height / 2; ++y)
        for (int x = 0; x < dc.width / 2; ++x) {
          const Eigen::Vector2d xy = Undistort(dc, {2 * x + 1.0, 2 * y + 1.0});
          const Eigen::Vector3d ray(xy.x(), xy.y(), 1);
          const Camera unit{Intrinsics{1, 1, 1, 1, 0, 0}, cam.cam_from_world};
          mm[static_cast<size_t>(y) * (dc.width / 2) + x] =
              static_cast<uint16_t>(std::lround(1000 * RoomDepth(unit, ray.x(), ray.y())));
        }
      fs::create_directories(scene / device / "depth");
      WritePngGrey16(scene / device / "depth" / StrCat("frame_00000", v, ".png"), dc.width / 2, dc.height / 2, mm);
    }
  }
  // Points on the floor and walls, each tracked by every view it projects into.
  uint64_t id = 1;
  for (double u = -1.8; u <= 1.8; u += 0.3)
    for (const Eigen::Vector3d& p : {Eigen::Vector3d(u, 0.4 * u, 0.0), Eigen::Vector3d(u, 1.5, 1.2), Eigen::Vector3d(-2.0, u / 1.3, 1.0)}) {
      ColmapPoint3D pt;
      pt.point3D_id = id;
      pt.xyz = p;
      for (auto& [iid, im] : m.images) {
        const Eigen::Vector3d x = d.pinhole[iid - 1].Project(p);
        if (x.z() <= 0 || x.x() < 0 || x.y() < 0 || x.x() > k.width || x.y() > k.height) continue;
        pt.track.push_back({iid, static_cast<uint32_t>(im.xys.size())});
        im.xys.push_back(dc.Distort({(x.x() - k.cx) / k.fx, (x.y() - k.cy) / k.fy}));
        im.point3D_ids.push_back(static_cast<int64_t>(id));
      }
      if (!pt.track.empty()) m.points3D[id++] = pt;
    }
  fs::create_directories(scene / device / "colmap");
  WriteColmapModelText(scene / device / "colmap", m);
  return d;
}

void WriteScans(const fs::path& scene) {
  fs::create_directories(scene / "scans");
  capture_testing::WriteRoomScanPly(scene / "scans" / "mesh_aligned_0.05.ply");
  std::string seg = "{\"sceneId\": \"test\", \"segIndices\": [";
  for (int v = 0; v < 24; ++v) seg += StrCat(v ? ", " : "", v / 4);  // one segment per face
  WriteText(scene / "scans" / "segments.json", seg + "]}");
  // Face 3 (the +y wall) unannotated: "other".
  WriteText(scene / "scans" / "segments_anno.json",
            "{\"segGroups\": [{\"id\": 0, \"label\": \"floor\", \"segments\": [0]}, {\"id\": 1, \"label\": \"Ceiling\", "
            "\"segments\": [1]}, {\"id\": 2, \"label\": \"wall\", \"segments\": [2, 4, 5]}]}");
}

// The DSLR's fisheye images come out as pinhole images of the room: against a pinhole render of the
// same camera they differ by little (JPEG, resampling), the fisheye originals by far more.
TEST(ScanNetppImport, DslrFisheyeBecomesPinholeSceneWithPointsAndLabelledGt) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = dir / "0a5c013435";
  const ColmapCamera fisheye{1, "OPENCV_FISHEYE", 160, 120, {70, 70, 81.5, 58.5, 0.08, -0.02, 0.01, -0.002}};
  const Device dslr = WriteDevice(scene, "dslr", fisheye);
  WriteScans(scene);
  const ScanNetppImportResult r = ImportScanNetpp(scene, dir / "out", {});
  EXPECT_EQ(r.images_in_model, 4u);
  ASSERT_EQ(r.frames_written, 4u);
  EXPECT_EQ(r.frames_undistorted, 4u);
  EXPECT_EQ(r.camera_models, "OPENCV_FISHEYE");
  EXPECT_GT(r.points, 10u);

  const Dataset ds = LoadDataset(dir / "out");
  ASSERT_EQ(ds.frames.size(), 4u);
  for (size_t v = 0; v < 4; ++v) {
    const Frame& f = ds.frames[v];
    EXPECT_EQ(f.stem, StrCat("DSC0000", v));
    EXPECT_DOUBLE_EQ(f.camera.intrinsics.cx, 80.0);
    EXPECT_DOUBLE_EQ(f.camera.intrinsics.fx, 70.0);
    EXPECT_LT((f.camera.Center() - dslr.pinhole[v].Center()).norm(), 1e-9);
    const ImageU8 undistorted = ReadImage(dir / "out" / "images" / f.name, 3);
    const ImageU8 pinhole = sfm_testing::Render(dslr.pinhole[v]);
    const ImageU8 original = ReadImage(scene / "dslr" / "resized_images" / StrCat("DSC0000", v, ".JPG"), 3);
    const double err = MeanAbsDiff(undistorted, pinhole);
    // JPEG alone costs ~1.5 levels here, the bilinear resampling of the fine texture ~3 more.
    EXPECT_LT(err, 7.0) << f.name;
    EXPECT_GT(MeanAbsDiff(original, pinhole), 6 * err) << f.name;
    // Half a pixel off (the other pixel-centre convention) is measurably worse.
    Intrinsics shifted = f.camera.intrinsics;
    shifted.cx += 0.5, shifted.cy += 0.5;
    const DistortedCamera dc = DistortedCamera::FromColmap(fisheye, "test");
    EXPECT_GT(MeanAbsDiff(DecodeImage(EncodeJpeg(UndistortImage(original, dc, shifted), 95), "x"), pinhole), err + 1.0)
        << f.name;
  }
  // The keypoints re-projected into the undistorted images: each track's pixel is its point's projection.
  const ColmapModel out = ReadColmapModel(dir / "out" / "sparse" / "0");
  for (const auto& [id, p] : out.points3D)
    for (const ColmapTrackElement& t : p.track) {
      const ColmapImage& im = out.images.at(t.image_id);
      const Eigen::Vector3d x = dslr.pinhole[t.image_id - 1].Project(p.xyz);
      EXPECT_LT((im.xys.at(t.point2D_idx) - x.head<2>()).norm(), 1e-6);
    }
  ASSERT_TRUE(r.wrote_labels);
  const std::vector<uint8_t> want = {1, 1, 2, 2, 0, 0, 3, 3, 0, 0, 0, 0};
  EXPECT_EQ(ReadNpy(dir / "out" / "gt" / "mesh_labels.npy").bytes, want);
  EXPECT_THROW_WITH(ImportScanNetpp(scene, dir / "out", {}), "already holds a scene");
}

// The iPhone (OPENCV camera) with its LiDAR depth: the depth prior in the undistorted camera matches
// the room's depth there (millimetre steps, nearest from half the resolution).
TEST(ScanNetppImport, IphoneDepthIsUndistortedWithItsColourCamera) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = dir / "scene";
  const ColmapCamera opencv{1, "OPENCV", 160, 120, {110, 111, 79.0, 61.0, -0.12, 0.03, 0.001, -0.0015}};
  const Device iphone = WriteDevice(scene, "iphone", opencv);
  ScanNetppImportOptions o;
  o.device = "iphone";
  o.sensor_depth_priors = true;
  o.frame_skip = 2;
  const ScanNetppImportResult r = ImportScanNetpp(scene, dir / "out", o);
  ASSERT_EQ(r.frames_written, 2u);  // frames 0 and 2
  EXPECT_EQ(r.depth_written, 2u);
  EXPECT_FALSE(r.wrote_mesh);
  ASSERT_EQ(r.warnings.size(), 1u);  // no scans/
  const Dataset ds = LoadDataset(dir / "out");
  ASSERT_EQ(ds.frames.size(), 2u);
  for (size_t n = 0; n < 2; ++n) {
    const Frame& f = ds.frames[n];
    ASSERT_TRUE(f.HasDepth());
    const torch::Tensor depth_map = f.Depth();
    const auto depth = depth_map.accessor<float, 2>();
    std::vector<double> err;
    for (int y = 0; y < 120; y += 2)
      for (int x = 0; x < 160; x += 2)
        if (depth[y][x] > 0) err.push_back(std::abs(depth[y][x] - RoomDepth(iphone.pinhole[2 * n], x + 0.5, y + 0.5)));
    ASSERT_GT(err.size(), 4000u);
    EXPECT_LT(Median(err), 0.01) << f.name;
  }
  o.device = "dslr";
  EXPECT_THROW_WITH(ImportScanNetpp(scene, dir / "out2", o), "only the iPhone has depth maps");
  o.sensor_depth_priors = false;
  EXPECT_THROW_WITH(ImportScanNetpp(scene, dir / "out2", o), "dslr: not found");
}

}  // namespace
}  // namespace atlasgs
