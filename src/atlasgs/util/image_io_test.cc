#include "atlasgs/util/image_io.h"

#include <gtest/gtest.h>

#include "atlasgs/util/error.h"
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

TEST(ImageIo, MissingOrCorruptFileNamesTheFile) {
  const auto dir = MakeTestDir();
  try {
    ReadImage(dir / "nope.png");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nope.png"), std::string::npos);
  }
}

}  // namespace
}  // namespace atlasgs
