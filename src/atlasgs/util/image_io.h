// 8-bit image files (PNG, JPEG, BMP, ... read; PNG written), interleaved HWC.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

namespace atlasgs {

struct ImageU8 {
  int width = 0, height = 0, channels = 0;
  std::vector<uint8_t> pixels;  // row-major, channels interleaved

  uint8_t& at(int x, int y, int c) { return pixels[(static_cast<size_t>(y) * width + x) * channels + c]; }
  uint8_t at(int x, int y, int c) const { return pixels[(static_cast<size_t>(y) * width + x) * channels + c]; }
};

// Reads any stb-supported format. `desired_channels` 0 keeps the file's channel count.
ImageU8 ReadImage(const std::filesystem::path& path, int desired_channels = 0);
// Reads only the size, without decoding.
void ReadImageSize(const std::filesystem::path& path, int* width, int* height);
void WritePng(const std::filesystem::path& path, const ImageU8& image);

}  // namespace atlasgs
