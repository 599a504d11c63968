// `atlasgs import scannetpp`: a ScanNet++ scene folder (data/<scene_id>: dslr/ or iphone/, scans/)
// turned into an AtlasGS-layout scene:
//   images/<stem>.jpg    the device's images (dslr/resized_images, iphone/rgb; or `images`), every
//                        frame_skip-th of its COLMAP model, undistorted to a pinhole camera of the same
//                        size and focal length with a centred principal point (the DSLR's
//                        OPENCV_FISHEYE, the iPhone's OPENCV), JPEG quality 95; pinhole images are
//                        copied unchanged. Priors must be computed on these undistorted images;
//   masks/<stem>.png     where the undistortion leaves pixels no source pixel covers (1 = use);
//   sparse/0/            the model's poses (ScanNet++'s are in the frame of its laser scan), one
//                        PINHOLE camera per device camera, and its points, their keypoints re-projected
//                        into the undistorted images (tracks of the images not kept are dropped);
//   depths/<stem>.npy    iPhone with sensor_depth_priors: iphone/depth/<stem>.png (16-bit mm, the
//                        LiDAR's 256 x 192), undistorted with the colour camera, nearest, in metres;
//   gt/mesh.ply, gt/mesh_labels.npy   scans/mesh_aligned_0.05.ply, and with scans/segments.json +
//                        segments_anno.json one class per face from the annotated labels ("wall",
//                        "floor", "ceiling"; anything else, unannotated included, other).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace atlasgs {

struct ScanNetppImportOptions {
  std::string device = "dslr";    // "dslr" | "iphone"
  std::filesystem::path images;   // empty: dslr/resized_images or iphone/rgb
  int frame_skip = 1;
  int max_frames = 0;             // > 0: at most this many, evenly spread over the kept ones
  bool sensor_depth_priors = false;  // iPhone: its depth maps as the depth prior
  bool overwrite = false;
  void Validate() const;
};

struct ScanNetppImportResult {
  size_t images_in_model = 0, frames_written = 0, frames_undistorted = 0, frames_with_mask = 0;
  size_t points = 0, depth_written = 0;
  std::string camera_models;  // e.g. "OPENCV_FISHEYE"
  bool wrote_mesh = false, wrote_labels = false;
  std::vector<double> label_shares;  // with labels: the faces' share per class (wall, floor, ceiling, other)
  std::vector<std::string> warnings;
};

ScanNetppImportResult ImportScanNetpp(const std::filesystem::path& scene, const std::filesystem::path& out,
                                      const ScanNetppImportOptions& options,
                                      const std::function<void(size_t, size_t)>& progress = {});

// One class per face (0 wall, 1 floor, 2 ceiling, 3 other) from ScanNet++'s segments.json
// ("segIndices": one segment per vertex) and segments_anno.json ("segGroups": [{"label", "segments"}]).
std::vector<uint8_t> ScanNetppFaceClasses(const std::filesystem::path& segments,
                                          const std::filesystem::path& annotations, size_t num_vertices,
                                          const std::vector<Eigen::Vector3i>& triangles);

}  // namespace atlasgs
