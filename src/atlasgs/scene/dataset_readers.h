// Readers for the on-disk layouts (README "Data layouts"):
// - AtlasGS: images/, sparse/ or sparse/0/ (COLMAP bin or txt), depths/<stem>.npy, normals/<stem>.png|.npy,
//   semantics/<stem>.npz|.png, optional masks/<stem>.png, optional sparse/structure_normal.txt.
// - COLMAP: the same without priors.
// - MonoSDF: cameras.npz + *_rgb.png, *_depth.npy, *_normal.npy, optional *_mask.npy.
// Every error names the offending file and says what is wrong.
#pragma once

#include <filesystem>

#include "atlasgs/scene/dataset.h"

namespace atlasgs {

struct DatasetOptions {
  // Downscale factor >= 1 applied on load to images, priors and intrinsics alike.
  double resolution = 1.0;
  bool load_images = true;  // false: cameras, point cloud and structure only (fast `info`)
  bool load_priors = true;
  // Depth priors outside (0, max_depth) are marked invalid (0), as the reference's 0 < d < 20 mask.
  double max_depth = 20.0;

  void Validate() const;
};

DatasetLayout DetectLayout(const std::filesystem::path& root);
// Whether a COLMAP-layout folder holds any of the AtlasGS layout's prior folders (depths/, normals/,
// semantics/), which makes it an AtlasGS dataset.
bool HasPriorFolders(const std::filesystem::path& root);
Dataset LoadDataset(const std::filesystem::path& root, const DatasetOptions& options = {});
// A frame's image, priors and intrinsics downscaled by `factor` >= 1 (frame_priors.h's filters),
// as loading with DatasetOptions::resolution does; unchanged where the size does not change.
void DownscaleFrame(Frame& frame, double factor);

Dataset LoadAtlasGSDataset(const std::filesystem::path& root, const DatasetOptions& options);
Dataset LoadMonoSDFDataset(const std::filesystem::path& root, const DatasetOptions& options);

// The COLMAP model folder of a dataset: sparse/0 if it holds a model, else sparse/. Throws if neither.
std::filesystem::path FindSparseModelDir(const std::filesystem::path& root);

}  // namespace atlasgs
