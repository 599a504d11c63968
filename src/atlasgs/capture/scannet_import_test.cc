#include "atlasgs/capture/scannet_import.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "atlasgs/capture/scannet_sens.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/scene/ply_reader.h"
#include "atlasgs/capture/capture_testing.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/median.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;
using capture_testing::RoomDepth;

Eigen::Matrix4d OpenCvK(const Intrinsics& k) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = k.fx, m(1, 1) = k.fy, m(0, 2) = k.cx - 0.5, m(1, 2) = k.cy - 0.5;
  return m;
}

// A ScanNet-like capture of the box room: colour 160 x 120 (JPEG), depth 80 x 60 of a slightly wider
// field of view (zlib, millimetres), 12 frames of which frame 4 lost its pose (-inf, as ScanNet).
struct Capture {
  Intrinsics colour{160, 120, 112, 112, 80, 60};
  Intrinsics depth{80, 60, 52, 52, 40.5, 29.5};
  std::vector<Camera> cameras;  // colour cameras, one per frame
};

Capture WriteCapture(const fs::path& path) {
  Capture c;
  SensHeader h;
  h.sensor_name = "StructureSensor";
  h.intrinsic_color = OpenCvK(c.colour);
  h.intrinsic_depth = OpenCvK(c.depth);
  h.color_width = 160, h.color_height = 120, h.depth_width = 80, h.depth_height = 60;
  std::vector<SensFrameData> frames;
  for (int v = 0; v < 12; ++v) {
    const double a = 2 * M_PI * v / 12;
    const Eigen::Vector3d eye(1.0 * std::cos(a), 0.7 * std::sin(a), 1.3 + 0.1 * std::sin(2 * a));
    const Eigen::Vector3d target(-1.0 * std::cos(a + 0.5), -0.7 * std::sin(a + 0.5), 1.2 + 0.5 * (v % 3 - 1));
    c.cameras.push_back(sfm_testing::LookAt(c.colour, eye, target));
    SensFrameData f;
    f.camera_to_world = c.cameras.back().cam_from_world.Inverse().Matrix();
    if (v == 4) f.camera_to_world.setConstant(-std::numeric_limits<double>::infinity());
    f.timestamp_color = f.timestamp_depth = 33333u * v;
    f.color = EncodeJpeg(sfm_testing::Render(c.cameras.back()), 95);
    const Camera dcam{c.depth, c.cameras.back().cam_from_world};
    for (int y = 0; y < 60; ++y)
      for (int x = 0; x < 80; ++x)
        f.depth.push_back(static_cast<uint16_t>(std::lround(1000 * RoomDepth(dcam, x + 0.5, y + 0.5))));
    frames.push_back(std::move(f));
  }
  WriteSensFile(path, h, frames);
  return c;
}

TEST(ScanNetSens, WritesAndReadsBackFramesPosesAndDepth) {
  const fs::path dir = MakeTestDir();
  const Capture c = WriteCapture(dir / "scene.sens");
  SensReader r(dir / "scene.sens");
  EXPECT_EQ(r.header().sensor_name, "StructureSensor");
  EXPECT_EQ(r.header().depth_width, 80);
  ASSERT_EQ(r.frames().size(), 12u);
  EXPECT_FALSE(r.frames()[4].HasValidPose());
  EXPECT_TRUE(r.frames()[5].HasValidPose());
  EXPECT_EQ(r.frames()[3].timestamp_color, 3u * 33333u);
  const std::vector<uint16_t> d = r.DepthUnits(7);
  const Camera dcam{c.depth, c.cameras[7].cam_from_world};
  EXPECT_EQ(d[31 * 80 + 17], static_cast<uint16_t>(std::lround(1000 * RoomDepth(dcam, 17.5, 31.5))));
  const ImageU8 colour = r.Color(7);
  EXPECT_EQ(colour.width, 160);
  EXPECT_EQ(colour.channels, 3);
}

// The capture becomes a scene atlasgs reads: the frames kept (every 2nd with a valid pose), their
// poses and intrinsics as written, a point cloud on the room's surfaces seen by its tracks' frames,
// the sensor depth at the colour resolution, and the GT mesh with one class per face.
TEST(ScanNetImport, CaptureBecomesAnAtlasGSSceneWithPosesPointsDepthAndLabelledGt) {
  const fs::path dir = MakeTestDir();
  const Capture c = WriteCapture(dir / "scene.sens");
  // The +y wall labelled 39 ("otherfurniture"), as a wall hidden behind furniture would be.
  capture_testing::WriteRoomScanPly(dir / "scene_vh_clean_2.ply");
  capture_testing::WriteRoomScanPly(dir / "scene_vh_clean_2.labels.ply", {2, 22, 1, 39, 1, 1});
  ScanNetImportOptions o;
  o.frame_skip = 2;
  o.mesh = dir / "scene_vh_clean_2.ply";
  o.labels = dir / "scene_vh_clean_2.labels.ply";
  o.sensor_depth_priors = true;
  o.point_voxel = 0.04;
  o.point_stride = 2;
  size_t last_done = 0;
  const ScanNetImportResult res =
      ImportScanNetSens(dir / "scene.sens", dir / "out", o, [&](size_t done, size_t) { last_done = done; });
  EXPECT_EQ(res.frames_in_file, 12u);
  EXPECT_EQ(res.frames_invalid_pose, 1u);
  ASSERT_EQ(res.frames_written, 5u);  // 0 2 6 8 10
  EXPECT_EQ(last_done, 5u);
  EXPECT_TRUE(res.warnings.empty());

  const Dataset ds = LoadDataset(dir / "out");
  ASSERT_EQ(ds.frames.size(), 5u);
  const std::vector<int> kept = {0, 10, 2, 6, 8};  // sorted by name
  for (size_t n = 0; n < kept.size(); ++n) {
    const Frame& f = ds.frames[n];
    const Camera& gt = c.cameras[kept[n]];
    EXPECT_EQ(f.stem, std::to_string(kept[n]));
    EXPECT_LT((f.camera.Center() - gt.Center()).norm(), 1e-5) << f.name;
    EXPECT_LT((f.camera.cam_from_world.rotation - gt.cam_from_world.rotation).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_NEAR(f.camera.intrinsics.cx, c.colour.cx, 1e-4);
    EXPECT_NEAR(f.camera.intrinsics.fx, c.colour.fx, 1e-4);
    ASSERT_TRUE(f.HasDepth());
    // Sensor depth at the colour pixels against the exact depth there: nearest resampling from a
    // grid half as fine, so within a few cm where the depth is smooth, and mostly much closer.
    std::vector<double> err;
    const torch::Tensor depth_map = f.Depth();
    const auto depth = depth_map.accessor<float, 2>();
    for (int y = 0; y < 120; y += 3)
      for (int x = 0; x < 160; x += 3)
        if (depth[y][x] > 0) err.push_back(std::abs(depth[y][x] - RoomDepth(gt, x + 0.5, y + 0.5)));
    ASSERT_GT(err.size(), 2000u);
    EXPECT_LT(Median(err), 0.01) << f.name;
  }
  // Points on the room's surface (voxel centroids of 1 mm depth steps), each seen by its tracks.
  ASSERT_GT(ds.points.size(), 500u);
  ASSERT_TRUE(ds.points.HasTracks());
  std::vector<double> dist;
  for (size_t i = 0; i < ds.points.size(); ++i) {
    dist.push_back(sfm_testing::DistanceToRoom(ds.points.xyz[i]));
    ASSERT_FALSE(ds.points.tracks[i].empty());
  }
  EXPECT_LT(Median(dist), 0.005);
  std::sort(dist.begin(), dist.end());
  EXPECT_LT(dist[dist.size() * 9 / 10], 0.02);

  ASSERT_TRUE(res.wrote_labels);
  const NpyArray labels = ReadNpy(dir / "out" / "gt" / "mesh_labels.npy");
  ASSERT_EQ(labels.NumElements(), 12);
  const std::vector<uint8_t> want = {1, 1, 2, 2, 0, 0, 3, 3, 0, 0, 0, 0};
  EXPECT_EQ(labels.bytes, want);
  EXPECT_NEAR(res.label_shares[0], 0.5, 1e-12);
  EXPECT_EQ(ParsePly(ReadFileBytes(dir / "out" / "gt" / "mesh.ply"), "mesh").triangles.size(), 12u);

  // A second import into the same folder refuses unless told to overwrite.
  EXPECT_THROW_WITH(ImportScanNetSens(dir / "scene.sens", dir / "out", o), "already holds a scene");
  o.overwrite = true;
  o.max_frames = 3;
  o.sensor_depth_priors = false;
  EXPECT_EQ(ImportScanNetSens(dir / "scene.sens", dir / "out2", o).frames_written, 3u);
}

// Damaged files are errors that name the file and what is wrong.
TEST(ScanNetSens, DamagedFilesAreErrorsNamingTheFile) {
  const fs::path dir = MakeTestDir();
  WriteCapture(dir / "scene.sens");
  const std::vector<uint8_t> bytes = ReadFileBytes(dir / "scene.sens");
  auto variant = [&](const std::string& name, std::vector<uint8_t> b) {
    WriteFileBytesAtomic(dir / name, b);
    return dir / name;
  };
  EXPECT_THROW_WITH(SensReader(variant("short.sens", {bytes.begin(), bytes.begin() + bytes.size() / 2})),
                    "short.sens: .sens file ends inside frame");
  std::vector<uint8_t> v = bytes;
  v[0] = 3;
  EXPECT_THROW_WITH(SensReader(variant("v3.sens", v)), "v3.sens: .sens version 3");
  // The depth compression field follows version, name, four matrices and the colour compression.
  const size_t name_len = std::string("StructureSensor").size();
  const size_t depth_type_at = 4 + 8 + name_len + 4 * 64 + 4;
  v = bytes;
  v[depth_type_at] = 2;
  EXPECT_THROW_WITH(SensReader(variant("occi.sens", v)), "(OCCI) is not supported");
  // A frame's depth stream damaged inside: the frame's depth read says so.
  SensReader good(dir / "scene.sens");
  v = bytes;
  for (size_t k = 2; k < 12; ++k) v[good.frames()[5].depth_offset + k] ^= 0x5A;
  SensReader damaged(variant("zlib.sens", v));
  EXPECT_THROW_WITH(damaged.DepthUnits(5), "zlib.sens frame 5 depth: zlib stream");
  // A header whose depth size no frame's zlib stream can inflate to: refused before allocating it.
  v = bytes;
  for (const size_t at : {depth_type_at + 12, depth_type_at + 16}) {
    const uint32_t side = 8192;
    std::memcpy(&v[at], &side, 4);
  }
  SensReader huge(variant("huge.sens", v));
  EXPECT_THROW_WITH(huge.DepthUnits(0), "huge.sens frame 0 depth: ");
  EXPECT_THROW_WITH(huge.DepthUnits(0), "zlib bytes cannot inflate to 8192 x 8192");
  EXPECT_THROW_WITH(SensReader(dir / "missing.sens"), "missing.sens: .sens file not found");
}

}  // namespace
}  // namespace atlasgs
