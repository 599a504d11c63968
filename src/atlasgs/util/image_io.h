// 8-bit image files (PNG, JPEG, BMP, ... read; PNG written), interleaved HWC; images held in memory
// (a ScanNet .sens frame's JPEG) decoded, and JPEG encoded.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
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

// A one-channel image of 8 or 16 bits (a depth PNG in millimetres, a label PNG) as its levels.
struct GreyLevels16 {
  int width = 0, height = 0;
  int bits = 8;  // of the file: 8 or 16
  std::vector<uint16_t> levels;
};
// Reads an image file's first channel at its bit depth (the same size checks as ReadImage).
GreyLevels16 ReadGreyLevels(const std::filesystem::path& path);
// A 16-bit greyscale PNG, its deflate stream in stored (uncompressed) blocks: ~2 bytes a pixel.
void WritePngGrey16(const std::filesystem::path& path, int width, int height, const std::vector<uint16_t>& levels);

// Decodes an image file's bytes held in memory; `source` names them in errors. The same size checks
// as ReadImage. With `expected_width` / `expected_height` > 0 the size the bytes declare must be
// that, checked before decoding: a few bytes of JPEG can declare 65519 x 1268 pixels, which take
// seconds to decode.
ImageU8 DecodeImage(const std::vector<uint8_t>& bytes, const std::string& source, int desired_channels = 0,
                    int expected_width = 0, int expected_height = 0);
// PNG file bytes of an image of 1 to 4 channels; `source` names it in errors.
std::vector<uint8_t> EncodePng(const ImageU8& image, const std::string& source = "EncodePng");
// JPEG file bytes of an image of 1 or 3 channels, quality 1..100.
std::vector<uint8_t> EncodeJpeg(const ImageU8& image, int quality = 95);

}  // namespace atlasgs
