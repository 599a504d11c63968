#include "atlasgs/util/image_io.h"

#include <gtest/gtest.h>

#include <cmath>

#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"  // ReadFileBytes, WriteFileBytesAtomic
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {

TEST(ImageIo, PngRoundTripIsLossless) {
  const auto dir = MakeTestDir();
  ImageU8 img;
  img.width = 7;
  img.height = 5;
  img.channels = 3;
  img.pixels.resize(7 * 5 * 3);
  for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<uint8_t>(i * 37 % 256);
  WritePng(dir / "a.png", img);
  ImageU8 back = ReadImage(dir / "a.png");
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.height, 5);
  EXPECT_EQ(back.channels, 3);
  EXPECT_EQ(back.pixels, img.pixels);
  int w = 0, h = 0;
  ReadImageSize(dir / "a.png", &w, &h);
  EXPECT_EQ(w, 7);
  EXPECT_EQ(h, 5);
}

// A smooth image survives JPEG at quality 95 within a few grey levels; DecodeImage reads both the JPEG
// and a PNG's bytes from memory, and names its source when the bytes are no image.
TEST(ImageIo, JpegEncodeAndInMemoryDecode) {
  ImageU8 img{40, 24, 3, std::vector<uint8_t>(40 * 24 * 3)};
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 40; ++x)
      for (int c = 0; c < 3; ++c) img.at(x, y, c) = static_cast<uint8_t>(40 + 4 * x + 3 * y + 20 * c);
  const std::vector<uint8_t> jpeg = EncodeJpeg(img, 95);
  ASSERT_GT(jpeg.size(), 4u);
  EXPECT_EQ(jpeg[0], 0xFF);
  EXPECT_EQ(jpeg[1], 0xD8);  // SOI marker
  const ImageU8 back = DecodeImage(jpeg, "frame 3");
  ASSERT_EQ(back.width, 40);
  ASSERT_EQ(back.height, 24);
  ASSERT_EQ(back.channels, 3);
  double err = 0;
  for (size_t i = 0; i < img.pixels.size(); ++i) err += std::abs(int(back.pixels[i]) - int(img.pixels[i]));
  EXPECT_LT(err / img.pixels.size(), 3.0);

  const auto dir = MakeTestDir();
  WritePng(dir / "a.png", img);
  EXPECT_EQ(DecodeImage(ReadFileBytes(dir / "a.png"), "a.png").pixels, img.pixels);
  EXPECT_EQ(EncodePng(img), ReadFileBytes(dir / "a.png"));
  // An expected size (a .sens header's) is checked before decoding.
  EXPECT_EQ(DecodeImage(jpeg, "frame 3", 3, 40, 24).width, 40);
  try {
    DecodeImage(jpeg, "frame 4", 3, 40, 25);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 4: the image declares 40 x 24, expected 40 x 25"), std::string::npos)
        << e.what();
  }
  try {
    DecodeImage(std::vector<uint8_t>(100, 7), "scene.sens frame 12 colour");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene.sens frame 12 colour"), std::string::npos) << e.what();
  }
}

// A full disk: the PNG writers (8- and 16-bit) fail naming the file and leave the previous image as
// it was, with no temporary file (stb's file writer reported success after a short write).
TEST(ImageIo, PngWriteOnAFullDiskIsAnErrorAndKeepsThePreviousImage) {
  const auto dir = MakeTestDir();
  ImageU8 noise{64, 64, 3, std::vector<uint8_t>(64 * 64 * 3)};
  for (size_t i = 0; i < noise.pixels.size(); ++i) noise.pixels[i] = static_cast<uint8_t>((i * 2654435761u) >> 13);
  const std::vector<uint16_t> levels(64 * 64, 40000);
  WritePng(dir / "rgb.png", ImageU8{2, 2, 3, std::vector<uint8_t>(12, 7)});
  WritePngGrey16(dir / "depth.png", 2, 2, {1, 2, 3, 4});
  const std::vector<uint8_t> rgb_before = ReadFileBytes(dir / "rgb.png"), depth_before = ReadFileBytes(dir / "depth.png");
  {
    ScopedFileSizeLimit full_disk(1024);
    ASSERT_TRUE(full_disk.ok());
    EXPECT_THROW_WITH(WritePng(dir / "rgb.png", noise), "rgb.png.tmp: write error (disk full");
    EXPECT_THROW_WITH(WritePngGrey16(dir / "depth.png", 64, 64, levels), "depth.png.tmp: write error (disk full");
  }
  EXPECT_EQ(ReadFileBytes(dir / "rgb.png"), rgb_before);
  EXPECT_EQ(ReadFileBytes(dir / "depth.png"), depth_before);
  EXPECT_FALSE(std::filesystem::exists(dir / "rgb.png.tmp"));
  EXPECT_FALSE(std::filesystem::exists(dir / "depth.png.tmp"));
  WritePng(dir / "rgb.png", noise);
  EXPECT_EQ(ReadImage(dir / "rgb.png").pixels, noise.pixels);
}

TEST(ImageIo, MissingOrCorruptFileNamesTheFile) {
  const auto dir = MakeTestDir();
  try {
    ReadImage(dir / "nope.png");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nope.png"), std::string::npos);
  }
}

// A header that claims far more pixels than the file holds is an error before any decoder allocates
// for it (fuzz finding: a 4 KB PNG claiming 6,291,520 x 48 took 900 MB and over a second).
TEST(ImageIo, HeaderClaimingMorePixelsThanTheFileHoldsIsAnError) {
  const auto dir = MakeTestDir();
  WritePng(dir / "small.png", ImageU8{8, 6, 3, std::vector<uint8_t>(8 * 6 * 3, 100)});
  std::vector<uint8_t> bytes = ReadFileBytes(dir / "small.png");
  auto claim = [&](uint32_t w, uint32_t h, const std::string& name) {
    std::vector<uint8_t> b = bytes;
    for (int k = 0; k < 4; ++k) b[16 + k] = static_cast<uint8_t>(w >> (24 - 8 * k)), b[20 + k] = static_cast<uint8_t>(h >> (24 - 8 * k));
    WriteFileBytesAtomic(dir / name, b);
    return dir / name;
  };
  const auto wide = claim(600000, 48, "wide.png");
  for (const bool size_only : {false, true}) {
    try {
      int w = 0, h = 0;
      if (size_only) ReadImageSize(wide, &w, &h);
      else ReadImage(wide, 3);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("wide.png: PNG header claims 600000 x 48 pixels, more than its"),
                std::string::npos) << e.what();
    }
  }
  try {
    ReadImage(claim(20000, 14000, "huge.png"), 3);  // under stb's own 2^30-byte limit
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("huge.png: image header claims 20000 x 14000 pixels"), std::string::npos)
        << e.what();
  }
  // A chunk longer than the file (stb would size its buffer by it first).
  std::vector<uint8_t> b = bytes;
  const size_t idat = 8 + 12 + 13;  // signature, IHDR chunk
  b[idat] = 0x3d, b[idat + 1] = 0x00, b[idat + 2] = 0x0f, b[idat + 3] = 0xc8;
  WriteFileBytesAtomic(dir / "chunk.png", b);
  try {
    ReadImage(dir / "chunk.png", 3);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("chunk.png: PNG chunk at byte 33 declares 1023414216 bytes"),
              std::string::npos) << e.what();
  }
  EXPECT_EQ(ReadImage(dir / "small.png", 3).width, 8);
}

}  // namespace
}  // namespace atlasgs
