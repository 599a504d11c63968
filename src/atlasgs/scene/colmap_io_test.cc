#include "atlasgs/scene/colmap_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {

ColmapModel MakeModel() {
  ColmapModel m;
  m.cameras[1] = {1, "PINHOLE", 64, 48, {50.5, 51.25, 31.5, 24.125}};
  m.cameras[2] = {2, "SIMPLE_PINHOLE", 32, 24, {20.0, 16.0, 12.0}};
  for (uint32_t i = 1; i <= 3; ++i) {
    ColmapImage img;
    img.image_id = i;
    img.qvec = Eigen::Vector4d(1, 0.1 * i, -0.05, 0.02).normalized();
    img.tvec = Eigen::Vector3d(0.1 * i, -0.2, 1.0 / 3.0);
    img.camera_id = i == 3 ? 2 : 1;
    img.name = "frame_" + std::to_string(i) + ".png";
    img.xys = {{1.5, 2.25}, {10.125, 3.0}};
    img.point3D_ids = {7, -1};
    m.images[i] = img;
  }
  ColmapPoint3D p;
  p.point3D_id = 7;
  p.xyz = Eigen::Vector3d(0.1, 0.2, 0.30000000000000004);
  p.rgb = Eigen::Matrix<uint8_t, 3, 1>(255, 0, 17);
  p.error = 0.5;
  p.track = {{1, 0}, {2, 0}, {3, 0}};
  m.points3D[7] = p;
  return m;
}

void ExpectEqual(const ColmapModel& a, const ColmapModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, c] : a.cameras) {
    const auto& d = b.cameras.at(id);
    EXPECT_EQ(c.model, d.model);
    EXPECT_EQ(c.width, d.width);
    EXPECT_EQ(c.height, d.height);
    EXPECT_EQ(c.params, d.params);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, i] : a.images) {
    const auto& j = b.images.at(id);
    EXPECT_EQ(i.qvec, j.qvec);
    EXPECT_EQ(i.tvec, j.tvec);
    EXPECT_EQ(i.camera_id, j.camera_id);
    EXPECT_EQ(i.name, j.name);
    EXPECT_EQ(i.xys, j.xys);
    EXPECT_EQ(i.point3D_ids, j.point3D_ids);
  }
  ASSERT_EQ(a.points3D.size(), b.points3D.size());
  for (const auto& [id, p] : a.points3D) {
    const auto& q = b.points3D.at(id);
    EXPECT_EQ(p.xyz, q.xyz);
    EXPECT_EQ(p.rgb, q.rgb);
    EXPECT_EQ(p.error, q.error);
    ASSERT_EQ(p.track.size(), q.track.size());
    for (size_t t = 0; t < p.track.size(); ++t) {
      EXPECT_EQ(p.track[t].image_id, q.track[t].image_id);
      EXPECT_EQ(p.track[t].point2D_idx, q.track[t].point2D_idx);
    }
  }
}

TEST(ColmapIo, BinaryTextBinaryRoundTripIsExact) {
  const auto dir = MakeTestDir();
  const ColmapModel m = MakeModel();
  WriteColmapModelBinary(dir / "bin", m);
  const ColmapModel from_bin = ReadColmapModel(dir / "bin");
  ExpectEqual(m, from_bin);
  WriteColmapModelText(dir / "txt", from_bin);
  const ColmapModel from_txt = ReadColmapModel(dir / "txt");
  ExpectEqual(m, from_txt);
  WriteColmapModelBinary(dir / "bin2", from_txt);
  ExpectEqual(m, ReadColmapModelBinary(dir / "bin2"));
}

// A NaN or zero rotation, a NaN translation: an error naming the file and the image, in both formats.
TEST(ColmapIo, NonFinitePoseNamesTheImage) {
  const auto dir = MakeTestDir();
  const double nan = std::nan("");
  for (int variant = 0; variant < 3; ++variant) {
    ColmapModel m = MakeModel();
    if (variant == 0) m.images[2].qvec[1] = nan;
    if (variant == 1) m.images[2].qvec.setZero();
    if (variant == 2) m.images[2].tvec[0] = std::numeric_limits<double>::infinity();
    for (const char* format : {"bin", "txt"}) {
      const std::filesystem::path d = dir / (std::string(format) + std::to_string(variant));
      if (std::string(format) == "bin") WriteColmapModelBinary(d, m);
      else WriteColmapModelText(d, m);
      try {
        ReadColmapModel(d);
        ADD_FAILURE() << "no error for variant " << variant << " (" << format << ")";
      } catch (const Error& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("images."), std::string::npos) << msg;
        // The text reader already refuses "nan" and "inf" as numbers, naming the line.
        const bool unparsable = std::string(format) == "txt" && variant != 1;
        EXPECT_NE(msg.find(unparsable ? "images.txt:7: expected IMAGE_ID"
                                      : "image 2 ('frame_2.png') has a zero or non-finite pose"),
                  std::string::npos)
            << msg;
      }
    }
  }
}

TEST(ColmapIo, NonFiniteIntrinsicsAreInvalid) {
  ColmapCamera cam{1, "PINHOLE", 64, 48, {50.5, 51.25, std::nan(""), 24.125}};
  EXPECT_THROW(ColmapCameraToIntrinsics(cam, "cameras.bin"), Error);
  cam.params = {std::numeric_limits<double>::infinity(), 51.25, 31.5, 24.125};
  EXPECT_THROW(ColmapCameraToIntrinsics(cam, "cameras.bin"), Error);
  cam.params = {50.5, 51.25, 31.5, 24.125};
  EXPECT_NO_THROW(ColmapCameraToIntrinsics(cam, "cameras.bin"));
}

TEST(ColmapIo, TruncatedBinaryNamesFileAndSaysTruncated) {
  const auto dir = MakeTestDir();
  WriteColmapModelBinary(dir, MakeModel());
  auto bytes = ReadFileBytes(dir / "images.bin");
  bytes.resize(bytes.size() - 5);
  WriteFileBytesAtomic(dir / "images.bin", bytes);
  try {
    ReadColmapModel(dir);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("images.bin"), std::string::npos) << msg;
    EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  }
}

TEST(ColmapIo, DistortedCameraAsksForUndistortion) {
  ColmapCamera cam{3, "OPENCV", 64, 48, {50, 50, 32, 24, 0.1, 0.01, 0, 0}};
  try {
    ColmapCameraToIntrinsics(cam, "sparse/cameras.bin");
    FAIL();
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("OPENCV"), std::string::npos);
    EXPECT_NE(msg.find("undistort"), std::string::npos);
    EXPECT_NE(msg.find("sparse/cameras.bin"), std::string::npos);
  }
  ColmapCamera simple{4, "SIMPLE_PINHOLE", 64, 48, {40, 31, 23}};
  Intrinsics k = ColmapCameraToIntrinsics(simple, "x");
  EXPECT_EQ(k.fx, 40);
  EXPECT_EQ(k.fy, 40);
  EXPECT_EQ(k.cx, 31);
}

TEST(ColmapIo, MalformedTextReportsLine) {
  const auto dir = MakeTestDir();
  WriteColmapModelText(dir, MakeModel());
  std::ofstream(dir / "cameras.txt") << "# header\n1 PINHOLE 64 48 50 50 32\n";
  try {
    ReadColmapModelText(dir);
    FAIL();
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("cameras.txt:2"), std::string::npos) << msg;
    EXPECT_NE(msg.find("expected 4"), std::string::npos) << msg;
  }
}

TEST(ColmapIo, MissingModelIsAClearError) {
  const auto dir = MakeTestDir();
  EXPECT_THROW(ReadColmapModel(dir / "nothing"), Error);
  EXPECT_THROW(ReadColmapModel(dir), Error);
}

}  // namespace
}  // namespace atlasgs
