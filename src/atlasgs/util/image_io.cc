#include "atlasgs/util/image_io.h"

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"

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

// stb's decoded pixels (null: the decoder failed) copied into an image and freed.
ImageU8 TakeDecoded(uint8_t* data, int w, int h, int channels, const std::string& source) {
  ATLASGS_CHECK(data != nullptr, source, ": cannot decode image (", stbi_failure_reason(), ")");
  ImageU8 img{w, h, channels, std::vector<uint8_t>(data, data + static_cast<size_t>(w) * h * channels)};
  stbi_image_free(data);
  return img;
}

}  // namespace

ImageU8 ReadImage(const std::filesystem::path& path, int desired_channels) {
  ATLASGS_CHECK(std::filesystem::exists(path), path.string(), ": image file not found");
  int w = 0, h = 0, c = 0;
  ATLASGS_CHECK(stbi_info(path.c_str(), &w, &h, &c) == 1, path.string(), ": cannot decode image (",
                stbi_failure_reason(), ")");
  CheckClaimedSize(path, w, h, c);
  return TakeDecoded(stbi_load(path.c_str(), &w, &h, &c, desired_channels), w, h,
                     desired_channels ? desired_channels : c, path.string());
}

void ReadImageSize(const std::filesystem::path& path, int* width, int* height) {
  int c = 0;
  ATLASGS_CHECK(stbi_info(path.c_str(), width, height, &c) == 1, path.string(),
                ": cannot read image header (", stbi_failure_reason(), ")");
  CheckClaimedSize(path, *width, *height, c);
}

// stb's write callback: appends the encoded bytes to a std::vector<uint8_t>.
static void AppendToVector(void* context, void* data, int size) {
  auto* v = static_cast<std::vector<uint8_t>*>(context);
  v->insert(v->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
}

std::vector<uint8_t> EncodePng(const ImageU8& img, const std::string& source) {
  ATLASGS_CHECK(img.width > 0 && img.height > 0 && img.channels >= 1 && img.channels <= 4 &&
                    img.pixels.size() == static_cast<size_t>(img.width) * img.height * img.channels,
                source, ": invalid image size for PNG (", img.width, " x ", img.height, " x ", img.channels, ")");
  std::vector<uint8_t> png;
  ATLASGS_CHECK(stbi_write_png_to_func(AppendToVector, &png, img.width, img.height, img.channels, img.pixels.data(),
                                       img.width * img.channels) != 0,
                source, ": the PNG encoder failed");
  return png;
}

void WritePng(const std::filesystem::path& path, const ImageU8& img) {
  // Encoded in memory, then written and renamed with every byte checked: stb's file writer reports
  // success on a full disk after a short write, which left truncated PNGs in place of good ones.
  WriteFileBytesAtomic(path, EncodePng(img, path.string()));
}

ImageU8 DecodeImage(const std::vector<uint8_t>& bytes, const std::string& source, int desired_channels,
                    int expected_width, int expected_height) {
  ATLASGS_CHECK(!bytes.empty() && bytes.size() <= static_cast<size_t>(std::numeric_limits<int>::max()), source,
                ": cannot decode image of ", bytes.size(), " bytes");
  const int n = static_cast<int>(bytes.size());
  int w = 0, h = 0, c = 0;
  ATLASGS_CHECK(stbi_info_from_memory(bytes.data(), n, &w, &h, &c) == 1, source, ": cannot decode image (",
                stbi_failure_reason(), ")");
  ATLASGS_CHECK(w > 0 && h > 0 && static_cast<int64_t>(w) * h <= kMaxPixels, source, ": image header claims ", w,
                " x ", h, " pixels (at most ", kMaxPixels, " are read)");
  ATLASGS_CHECK((expected_width <= 0 || w == expected_width) && (expected_height <= 0 || h == expected_height), source,
                ": the image declares ", w, " x ", h, ", expected ", expected_width, " x ", expected_height);
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const bool png = bytes.size() >= 8 && std::memcmp(bytes.data(), kPng, 8) == 0;
  ATLASGS_CHECK(!png || static_cast<uint64_t>(w) * h * std::max(c, 1) <= 1032 * bytes.size() + 4096, source,
                ": PNG header claims ", w, " x ", h, " pixels, more than its ", bytes.size(),
                " bytes can hold (truncated or damaged)");
  return TakeDecoded(stbi_load_from_memory(bytes.data(), n, &w, &h, &c, desired_channels), w, h,
                     desired_channels ? desired_channels : c, source);
}

std::vector<uint8_t> EncodeJpeg(const ImageU8& img, int quality) {
  ATLASGS_CHECK(img.width > 0 && img.height > 0 && (img.channels == 1 || img.channels == 3) &&
                    img.pixels.size() == static_cast<size_t>(img.width) * img.height * img.channels,
                "EncodeJpeg: invalid image (", img.width, " x ", img.height, " x ", img.channels, ")");
  ATLASGS_CHECK(quality >= 1 && quality <= 100, "EncodeJpeg: quality must be in 1..100, got ", quality);
  std::vector<uint8_t> out;
  ATLASGS_CHECK(stbi_write_jpg_to_func(AppendToVector, &out, img.width, img.height, img.channels, img.pixels.data(),
                                       quality) != 0,
                "EncodeJpeg: the encoder failed");
  return out;
}

GreyLevels16 ReadGreyLevels(const std::filesystem::path& path) {
  int w = 0, h = 0;
  ReadImageSize(path, &w, &h);  // existence, decodability and the claimed size
  GreyLevels16 out;
  if (!stbi_is_16_bit(path.c_str())) {
    const ImageU8 img = ReadImage(path, 1);
    out.width = img.width, out.height = img.height;
    out.levels.assign(img.pixels.begin(), img.pixels.end());
    return out;
  }
  int c = 0;
  std::unique_ptr<uint16_t, void (*)(void*)> px(stbi_load_16(path.c_str(), &w, &h, &c, 1), stbi_image_free);
  ATLASGS_CHECK(px != nullptr, path.string(), ": cannot decode image (", stbi_failure_reason(), ")");
  out.width = w, out.height = h, out.bits = 16;
  out.levels.assign(px.get(), px.get() + static_cast<size_t>(w) * h);
  return out;
}

namespace {
uint32_t Crc32(const uint8_t* p, size_t n, uint32_t crc = 0xffffffffu) {
  for (size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int k = 0; k < 8; ++k) crc = crc & 1 ? (crc >> 1) ^ 0xedb88320u : crc >> 1;
  }
  return crc;
}
}  // namespace

void WritePngGrey16(const std::filesystem::path& path, int w, int h, const std::vector<uint16_t>& v) {
  ATLASGS_CHECK(w > 0 && h > 0 && v.size() == static_cast<size_t>(w) * h, path.string(),
                ": invalid 16-bit image (", w, " x ", h, ", ", v.size(), " values)");
  std::vector<uint8_t> raw;
  raw.reserve(static_cast<size_t>(h) * (2 * w + 1));
  for (int y = 0; y < h; ++y) {
    raw.push_back(0);  // filter: none
    for (int x = 0; x < w; ++x) {
      const uint16_t l = v[static_cast<size_t>(y) * w + x];
      raw.push_back(static_cast<uint8_t>(l >> 8)), raw.push_back(static_cast<uint8_t>(l & 255));
    }
  }
  std::vector<uint8_t> z = {0x78, 0x01};
  for (size_t at = 0; at < raw.size(); at += 65535) {
    const size_t n = std::min<size_t>(65535, raw.size() - at);
    z.push_back(at + n == raw.size());
    z.push_back(static_cast<uint8_t>(n & 255)), z.push_back(static_cast<uint8_t>(n >> 8));
    z.push_back(static_cast<uint8_t>(~n & 255)), z.push_back(static_cast<uint8_t>((~n >> 8) & 255));
    z.insert(z.end(), raw.begin() + at, raw.begin() + at + n);
  }
  uint32_t a = 1, b = 0;
  for (uint8_t c : raw) a = (a + c) % 65521, b = (b + a) % 65521;
  for (int s : {24, 16, 8, 0}) z.push_back(static_cast<uint8_t>(((b << 16) | a) >> s));
  std::vector<uint8_t> file = {137, 80, 78, 71, 13, 10, 26, 10};
  auto chunk = [&](const char* type, const std::vector<uint8_t>& data) {
    std::vector<uint8_t> body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    const uint32_t len = static_cast<uint32_t>(data.size()), crc = ~Crc32(body.data(), body.size());
    for (int s : {24, 16, 8, 0}) file.push_back(static_cast<uint8_t>(len >> s));
    file.insert(file.end(), body.begin(), body.end());
    for (int s : {24, 16, 8, 0}) file.push_back(static_cast<uint8_t>(crc >> s));
  };
  std::vector<uint8_t> ihdr;
  for (uint32_t d : {static_cast<uint32_t>(w), static_cast<uint32_t>(h)})
    for (int s : {24, 16, 8, 0}) ihdr.push_back(static_cast<uint8_t>(d >> s));
  ihdr.insert(ihdr.end(), {16, 0, 0, 0, 0});  // 16-bit greyscale
  chunk("IHDR", ihdr);
  chunk("IDAT", z);
  chunk("IEND", {});
  WriteFileBytesAtomic(path, file);
}

}  // namespace atlasgs
