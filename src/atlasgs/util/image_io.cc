#include "atlasgs/util/image_io.h"

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <memory>

#include "atlasgs/util/error.h"

namespace atlasgs {

namespace {

// 16384 x 16384, far above any capture we train on (stb's own limit is 2^30 bytes, 358 Mpx of RGB).
constexpr int64_t kMaxPixels = int64_t{1} << 28;

// The decoders allocate what the header claims before they find that the data is not there (fuzz
// findings): a 4 KB PNG whose header said 6,291,520 x 48 took 900 MB and > 1 s, and a 331-byte PNG
// whose IDAT chunk claimed 1 GB took a 1 GB buffer (stb grows it to a chunk's declared length before
// reading). Checked first, from the chunk headers only: the size is sane, every chunk of a PNG fits
// the file, and its pixels fit what its deflate stream could hold (at most ~1032x its bytes).
void CheckClaimedSize(const std::filesystem::path& path, int w, int h, int c) {
  ATLASGS_CHECK(w > 0 && h > 0 && static_cast<int64_t>(w) * h <= kMaxPixels, path.string(), ": image header claims ",
                w, " x ", h, " pixels (at most ", kMaxPixels, " are read)");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  unsigned char magic[8] = {0};
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!f || std::fread(magic, 1, 8, f.get()) != 8 || std::memcmp(magic, kPng, 8) != 0) return;
  const uint64_t bytes = std::filesystem::file_size(path);
  uint64_t at = 8;
  unsigned char head[8];
  while (at + 12 <= bytes && std::fseek(f.get(), static_cast<long>(at), SEEK_SET) == 0 &&
         std::fread(head, 1, 8, f.get()) == 8) {
    const uint64_t len = (uint64_t{head[0]} << 24) | (uint64_t{head[1]} << 16) | (uint64_t{head[2]} << 8) | head[3];
    ATLASGS_CHECK(len + 12 <= bytes - at, path.string(), ": PNG chunk at byte ", at, " declares ", len,
                  " bytes, more than the file holds (truncated or damaged file)");
    if (std::memcmp(head + 4, "IEND", 4) == 0) break;
    at += 12 + len;
  }
  const uint64_t raw = static_cast<uint64_t>(w) * h * static_cast<uint64_t>(std::max(c, 1));
  ATLASGS_CHECK(raw <= 1032 * bytes + 4096, path.string(), ": PNG header claims ", w, " x ", h,
                " pixels, more than its ", bytes, " bytes can hold (truncated or damaged file)");
}

}  // namespace

ImageU8 ReadImage(const std::filesystem::path& path, int desired_channels) {
  ATLASGS_CHECK(std::filesystem::exists(path), path.string(), ": image file not found");
  int w = 0, h = 0, c = 0;
  ATLASGS_CHECK(stbi_info(path.c_str(), &w, &h, &c) == 1, path.string(), ": cannot decode image (",
                stbi_failure_reason(), ")");
  CheckClaimedSize(path, w, h, c);
  uint8_t* data = stbi_load(path.c_str(), &w, &h, &c, desired_channels);
  ATLASGS_CHECK(data != nullptr, path.string(), ": cannot decode image (", stbi_failure_reason(), ")");
  ImageU8 img;
  img.width = w;
  img.height = h;
  img.channels = desired_channels ? desired_channels : c;
  img.pixels.assign(data, data + static_cast<size_t>(w) * h * img.channels);
  stbi_image_free(data);
  return img;
}

void ReadImageSize(const std::filesystem::path& path, int* width, int* height) {
  int c = 0;
  ATLASGS_CHECK(stbi_info(path.c_str(), width, height, &c) == 1, path.string(),
                ": cannot read image header (", stbi_failure_reason(), ")");
  CheckClaimedSize(path, *width, *height, c);
}

void WritePng(const std::filesystem::path& path, const ImageU8& img) {
  ATLASGS_CHECK(img.width > 0 && img.height > 0 && img.channels >= 1 && img.channels <= 4, path.string(),
                ": invalid image size for PNG");
  const std::string tmp = path.string() + ".tmp.png";
  ATLASGS_CHECK(stbi_write_png(tmp.c_str(), img.width, img.height, img.channels, img.pixels.data(),
                               img.width * img.channels) != 0,
                path.string(), ": failed to write PNG");
  std::filesystem::rename(tmp, path);
}

}  // namespace atlasgs
