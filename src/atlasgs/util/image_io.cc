#include "atlasgs/util/image_io.h"

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include <cstring>

#include "atlasgs/util/error.h"

namespace atlasgs {

ImageU8 ReadImage(const std::filesystem::path& path, int desired_channels) {
  ATLASGS_CHECK(std::filesystem::exists(path), path.string(), ": image file not found");
  int w = 0, h = 0, c = 0;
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
