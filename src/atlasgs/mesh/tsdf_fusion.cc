#include "atlasgs/mesh/tsdf_fusion.h"

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>

#include <algorithm>
#include <cmath>

#include "atlasgs/mesh/open3d_mesh.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace o3d = open3d;

void TsdfOptions::Validate() const {
  ATLASGS_CHECK(voxel_size > 0, "TSDF voxel size must be > 0, got ", voxel_size);
  ATLASGS_CHECK(sdf_trunc > 0 || truncation_voxels > 0, "TSDF truncation must be > 0 (sdf_trunc ", sdf_trunc,
                ", truncation_voxels ", truncation_voxels, ")");
  ATLASGS_CHECK(Truncation() >= voxel_size, "TSDF truncation ", Truncation(), " m is below one voxel (", voxel_size,
                " m)");
  ATLASGS_CHECK(depth_cut > 0, "TSDF depth cut must be > 0, got ", depth_cut);
}

Open3DPinhole ToOpen3DPinhole(const Intrinsics& k) {
  return {k.width, k.height, k.fx, k.fy, k.cx - 0.5, k.cy - 0.5};
}

TsdfFusion::TsdfFusion(const TsdfOptions& options) : options_(options) {
  options_.Validate();
  volume_ = std::make_unique<o3d::pipelines::integration::ScalableTSDFVolume>(
      options_.voxel_size, options_.Truncation(),
      options_.use_color ? o3d::pipelines::integration::TSDFVolumeColorType::RGB8
                         : o3d::pipelines::integration::TSDFVolumeColorType::NoColor);
}

TsdfFusion::~TsdfFusion() = default;

void TsdfFusion::Integrate(const Camera& camera, const float* depth, const float* rgb) {
  const Intrinsics& k = camera.intrinsics;
  ATLASGS_CHECK(k.IsValid(), "TSDF fusion: invalid camera intrinsics ", k.width, "x", k.height);
  ATLASGS_CHECK(depth != nullptr, "TSDF fusion: no depth map");
  const int w = k.width, h = k.height;
  o3d::geometry::Image d, c;
  d.Prepare(w, h, 1, 4);
  c.Prepare(w, h, 3, 1);
  float* dp = d.PointerAs<float>();
  uint8_t* cp = c.PointerAs<uint8_t>();
  const size_t n = size_t(w) * h;
  for (size_t i = 0; i < n; ++i) dp[i] = std::isfinite(depth[i]) && depth[i] > 0 ? depth[i] : 0.f;
  if (rgb != nullptr) {
    for (size_t i = 0; i < 3 * n; ++i)
      cp[i] = uint8_t(std::lround(255.0 * std::clamp(double(rgb[i]), 0.0, 1.0)));
  } else {
    std::fill(cp, cp + 3 * n, uint8_t(128));
  }
  // depth_scale 1 (metres), depth_trunc = depth cut (depths >= cut become 0, i.e. invalid).
  auto rgbd = o3d::geometry::RGBDImage::CreateFromColorAndDepth(c, d, 1.0, options_.depth_cut, false);
  const Open3DPinhole p = ToOpen3DPinhole(k);
  const o3d::camera::PinholeCameraIntrinsic intr(p.width, p.height, p.fx, p.fy, p.cx, p.cy);
  volume_->Integrate(*rgbd, intr, camera.cam_from_world.Matrix());
  ++num_integrated_;
}

TriangleMesh TsdfFusion::Extract() const {
  auto m = volume_->ExtractTriangleMesh();
  TriangleMesh out = FromOpen3D(*m);
  if (!options_.use_color) out.vertex_colors.clear();
  return out;
}

}  // namespace atlasgs
