// TSDF fusion of depth (and colour) maps into a triangle mesh with Open3D's ScalableTSDFVolume, as the
// reference's mesh extraction (atlasgs-reference.md §7, building-blocks.md §A9).
//
// Pixel convention: atlasgs intrinsics are COLMAP's (pixel (i, j) is centred at (i + 0.5, j + 0.5)),
// Open3D projects a voxel to pixel floor(u + 0.5), i.e. integer pixel centres. The Open3D intrinsics
// are therefore (fx, fy, cx - 0.5, cy - 0.5); a centred camera (cx = W/2) becomes the reference's
// (W - 1)/2.
#pragma once

#include <memory>

#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/ply_io.h"

namespace open3d::pipelines::integration {
class ScalableTSDFVolume;
}

namespace atlasgs {

struct TsdfOptions {
  double voxel_size = 0.01;       // metres (the reference uses the model's voxel_size, 0.01)
  double sdf_trunc = -1;          // metres; < 0: truncation_voxels * voxel_size
  double truncation_voxels = 5;   // the reference's default 5 voxels
  double depth_cut = 10.0;        // depths >= this are ignored (Open3D depth_trunc)
  bool use_color = true;          // fuse RGB8 colour (vertex colours in the mesh)

  double Truncation() const { return sdf_trunc > 0 ? sdf_trunc : truncation_voxels * voxel_size; }
  void Validate() const;
};

// Intrinsics for Open3D's integer-pixel-centre convention (see the header comment).
struct Open3DPinhole {
  int width, height;
  double fx, fy, cx, cy;
};
Open3DPinhole ToOpen3DPinhole(const Intrinsics& k);

class TsdfFusion {
 public:
  explicit TsdfFusion(const TsdfOptions& options);
  ~TsdfFusion();
  TsdfFusion(const TsdfFusion&) = delete;
  TsdfFusion& operator=(const TsdfFusion&) = delete;

  // depth: H x W row-major z-depth in metres (<= 0 or non-finite = invalid), H, W from the camera.
  // rgb: H x W x 3 row-major in [0, 1] (clamped), or nullptr (grey).
  void Integrate(const Camera& camera, const float* depth, const float* rgb = nullptr);
  // Marching cubes on the fused volume.
  TriangleMesh Extract() const;
  int num_integrated() const { return num_integrated_; }

 private:
  TsdfOptions options_;
  std::unique_ptr<open3d::pipelines::integration::ScalableTSDFVolume> volume_;
  int num_integrated_ = 0;
};

}  // namespace atlasgs
