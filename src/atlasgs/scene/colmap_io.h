// COLMAP sparse models (cameras, images, points3D) in binary and text form, read and written as
// COLMAP itself does (scene/reconstruction_io_{binary,text} layouts).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "atlasgs/scene/camera.h"

namespace atlasgs {

struct ColmapCamera {
  uint32_t camera_id = 0;
  std::string model;  // "PINHOLE", "SIMPLE_PINHOLE", "OPENCV", ...
  uint64_t width = 0, height = 0;
  std::vector<double> params;  // in COLMAP's order for the model
};

struct ColmapImage {
  uint32_t image_id = 0;
  Eigen::Vector4d qvec{1, 0, 0, 0};  // cam_from_world rotation, (w, x, y, z)
  Eigen::Vector3d tvec = Eigen::Vector3d::Zero();
  uint32_t camera_id = 0;
  std::string name;
  std::vector<Eigen::Vector2d> xys;   // keypoints (pixel coordinates, COLMAP convention)
  std::vector<int64_t> point3D_ids;   // -1 where the keypoint has no 3D point

  Rigid3 CamFromWorld() const { return Rigid3::FromQuaternionWxyz(qvec, tvec); }
};

struct ColmapTrackElement {
  uint32_t image_id = 0;
  uint32_t point2D_idx = 0;
};

struct ColmapPoint3D {
  uint64_t point3D_id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  Eigen::Matrix<uint8_t, 3, 1> rgb = Eigen::Matrix<uint8_t, 3, 1>::Zero();
  double error = 0;
  std::vector<ColmapTrackElement> track;
};

struct ColmapModel {
  std::map<uint32_t, ColmapCamera> cameras;
  std::map<uint32_t, ColmapImage> images;
  std::map<uint64_t, ColmapPoint3D> points3D;
};

// Number of parameters of a COLMAP camera model name, or -1 for an unknown model.
int ColmapCameraModelNumParams(const std::string& model);
// Intrinsics of a PINHOLE or SIMPLE_PINHOLE camera; any distorted model throws an Error asking for
// undistorted images (`source` names the file).
Intrinsics ColmapCameraToIntrinsics(const ColmapCamera& camera, const std::string& source);

// Reads `dir`/{cameras,images,points3D}.bin, or .txt when no .bin exists. Errors name the file.
ColmapModel ReadColmapModel(const std::filesystem::path& dir);
ColmapModel ReadColmapModelBinary(const std::filesystem::path& dir);
ColmapModel ReadColmapModelText(const std::filesystem::path& dir);
void WriteColmapModelBinary(const std::filesystem::path& dir, const ColmapModel& model);
void WriteColmapModelText(const std::filesystem::path& dir, const ColmapModel& model);

}  // namespace atlasgs
