// `atlasgs import scannet`: a raw ScanNet capture (`<scene>.sens`, optionally its
// `<scene>_vh_clean_2.ply` mesh and `<scene>_vh_clean_2.labels.ply` labels) turned into a scene of the
// AtlasGS layout that `atlasgs train` reads and `atlasgs eval --protocol scannet` scores:
//   images/<frame>.jpg   every frame_skip-th frame with a valid pose, the stored JPEG bytes unchanged
//                        (named by the frame index, as ScanNet's SensReader exports them, so that
//                        priors computed on those exports match by stem);
//   sparse/0/            one PINHOLE camera (the colour intrinsics; ScanNet's OpenCV principal point
//                        + 0.5 px, COLMAP's pixel convention), the frames' world-to-camera poses, and
//                        a point cloud back-projected from the sensor depth (voxel centroids, coloured
//                        from the frames, each with a track of the frames whose depth fell in it);
//   depths/<frame>.npy   with sensor_depth_priors: the sensor depth in metres at the colour
//                        resolution (0 where none), the metric depth prior of the layout;
//   gt/mesh.ply, gt/mesh_labels.npy   the mesh, and the NYU40 vertex labels as one class per face
//                        (wall 1, floor 2, ceiling 22; everything else, unannotated included, other).
// Normal and semantic priors do not come with ScanNet: `atlasgs priors import` adds them.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace atlasgs {

struct ScanNetImportOptions {
  int frame_skip = 10;  // ScanNet records at 30 Hz; 10 keeps 3 frames a second
  int max_frames = 0;   // > 0: at most this many (evenly spread over the kept ones)
  std::filesystem::path mesh;    // <scene>_vh_clean_2.ply -> gt/mesh.ply (empty: none)
  std::filesystem::path labels;  // <scene>_vh_clean_2.labels.ply -> gt/mesh_labels.npy (needs mesh)
  bool sensor_depth_priors = false;  // write depths/ from the sensor
  double point_voxel = 0.05;         // metres; the back-projected cloud's voxel
  int point_stride = 4;              // every point_stride-th depth pixel in x and y
  double min_depth = 0.1, max_depth = 6.0;  // metres; sensor depths outside are ignored
  bool overwrite = false;                   // replace an existing scene folder's files
  void Validate() const;
};

struct ScanNetImportResult {
  size_t frames_in_file = 0, frames_invalid_pose = 0, frames_written = 0;
  size_t points = 0;
  bool wrote_mesh = false, wrote_labels = false;
  std::vector<double> label_shares;  // with labels: the faces' share per class (wall, floor, ceiling, other)
  std::vector<std::string> warnings;
};

// Progress: (frames done, frames to write).
ScanNetImportResult ImportScanNetSens(const std::filesystem::path& sens, const std::filesystem::path& out,
                                      const ScanNetImportOptions& options,
                                      const std::function<void(size_t, size_t)>& progress = {});

// The 4 classes of NYU40 ids: 1 wall -> 0, 2 floor -> 1, 22 ceiling -> 2, anything else -> 3.
int Nyu40ToClass(int64_t nyu40);

}  // namespace atlasgs
