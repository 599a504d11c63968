// libFuzzer harness: a MonoSDF cameras.npz beside two 8x6 *_rgb.png images and a 3-point
// points3D.ply (written once), read by the MonoSDF reader without images or priors: the npz, the
// world/scale matrices, their decomposition into intrinsics and pose, and the checks that follow.
// The point cloud keeps the reader from drawing its 100k-point random cloud, which takes over the
// 1 s limit under the sanitizers on valid inputs (milliseconds in a release build); that path is
// covered by scene.MonoSDFReader.* (it had a real hang, found here first).
#include "atlasgs/fuzz/fuzz_input.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/util/error.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/util/image_io.h"

namespace {
const std::filesystem::path& SceneDir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = atlasgs::fuzz::ScratchDir() / "monosdf";
    std::filesystem::create_directories(d);
    atlasgs::ImageU8 img;
    img.width = 8, img.height = 6, img.channels = 3;
    img.pixels.assign(8 * 6 * 3, 128);
    atlasgs::WritePng(d / "000000_rgb.png", img);
    atlasgs::WritePng(d / "000001_rgb.png", img);
    atlasgs::PointCloud cloud;
    cloud.xyz = {{0, 0, 1}, {0.1, 0, 1}, {0, 0.1, 1}};
    cloud.rgb.assign(3, Eigen::Vector3f(0.5f, 0.5f, 0.5f));
    atlasgs::WritePointCloudPly(d / "points3D.ply", cloud);
    return d;
  }();
  return dir;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path& dir = SceneDir();
  atlasgs::fuzz::WriteBytes(dir / "cameras.npz", data, size);
  atlasgs::DatasetOptions options;
  options.load_images = false;
  options.load_priors = false;
  try {
    (void)atlasgs::LoadMonoSDFDataset(dir, options);
  } catch (const atlasgs::Error&) {
  }
  return 0;
}
