// Undistortion of COLMAP's distorted camera models into pinhole images, for captures that ship
// distorted images with their COLMAP model (ScanNet++'s DSLR fisheye, its iPhone OPENCV camera).
// Models and parameter order as COLMAP's: SIMPLE_RADIAL (f cx cy k), RADIAL (f cx cy k1 k2), OPENCV
// (fx fy cx cy k1 k2 p1 p2), OPENCV_FISHEYE (fx fy cx cy k1 k2 k3 k4); PINHOLE and SIMPLE_PINHOLE
// pass through.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/util/image_io.h"

namespace atlasgs {

struct DistortedCamera {
  enum class Model { kPinhole, kRadial, kOpenCv, kFisheye };
  Model model = Model::kPinhole;
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double k[4] = {0, 0, 0, 0};  // radial (k1 k2, or fisheye k1..k4)
  double p[2] = {0, 0};        // OPENCV tangential

  // `source` names the model file in errors (an unsupported model, a wrong parameter count).
  static DistortedCamera FromColmap(const ColmapCamera& camera, const std::string& source);
  bool IsPinhole() const { return model == Model::kPinhole; }
  // The pixel (COLMAP's convention) where the ray through normalised pinhole coordinates (x, y, 1)
  // lands in the distorted image.
  Eigen::Vector2d Distort(const Eigen::Vector2d& xy) const;
};

// The pinhole camera the undistorted image has: the same size and focal lengths, the principal
// point at the image centre. A fisheye's pinhole image of the same focal length sees less than
// the fisheye, so (as OpenCV's fisheye undistortion with balance 0) it has no empty border.
Intrinsics UndistortedIntrinsics(const DistortedCamera& camera);

// The image resampled (bilinear) to `target`; `valid`, when given, gets 1 where the ray fell inside
// the distorted image and 0 elsewhere (those pixels are black).
ImageU8 UndistortImage(const ImageU8& image, const DistortedCamera& camera, const Intrinsics& target,
                       std::vector<uint8_t>* valid = nullptr);

}  // namespace atlasgs
