// Helpers shared by the rasterizer tests (header-only, test binaries only).
#pragma once

#include <cstdint>
#include <vector>

#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/scene/camera.h"

namespace atlasgs {

// Owns every output image of one render.
template <typename S>
struct ImageSet {
  static constexpr int kNumChannels = 7;
  static constexpr int kChannelSizes[kNumChannels] = {3, 1, 1, 3, 1, 1, 4};
  static constexpr const char* kChannelNames[kNumChannels] = {
      "color", "depth_sum", "alpha", "normal", "median_depth", "distortion", "semantics"};
  std::vector<S> channels[kNumChannels];
  std::vector<int32_t> radii;

  ImageSet(int width, int height, int64_t surfels) {
    for (int c = 0; c < kNumChannels; ++c)
      channels[c].assign(size_t(width) * height * kChannelSizes[c], S(-7));  // poison
    radii.assign(surfels, -7);
  }
  raster_kernels::ImageOutputs<S> View() {
    return {channels[0].data(), channels[1].data(), channels[2].data(), channels[3].data(),
            channels[4].data(), channels[5].data(), channels[6].data()};
  }
};

inline Camera TestCamera(int width, int height, double cx, double cy) {
  Camera camera;
  camera.intrinsics = {width, height, 0.9 * width, 0.95 * width, cx, cy};
  // A rotated, translated camera so that no axis is special.
  const Eigen::Vector4d q = Eigen::Vector4d(0.9, 0.1, -0.2, 0.15).normalized();
  camera.cam_from_world = Rigid3::FromQuaternionWxyz(q, Eigen::Vector3d(0.3, -0.2, 0.5));
  return camera;
}

}  // namespace atlasgs
