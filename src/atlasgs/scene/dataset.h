// The in-memory dataset every later stage consumes: posed frames with optional priors, the initial
// point cloud and the optional Atlanta structure. Readers for the supported on-disk layouts are in
// dataset_readers.h; this header only defines the data.
#pragma once

#include <torch/torch.h>

#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "atlasgs/scene/camera.h"

namespace atlasgs {

// Semantic classes, the reference's order (index into the probability channel).
enum SemanticClass : int { kWall = 0, kFloor = 1, kCeiling = 2, kOther = 3, kNumSemanticClasses = 4 };

struct Frame {
  std::string name;  // image file name relative to the image folder, e.g. "000000.png"
  std::string stem;  // name without folder and extension; priors are looked up by it
  Camera camera;
  // All tensors are float32 on the CPU, H x W = camera.intrinsics.height x width.
  torch::Tensor image;          // [H,W,3] RGB in [0,1]
  torch::Tensor depth;          // [H,W] prior depth (z), 0 where invalid; undefined if absent
  torch::Tensor depth_far;      // [H,W] 1 where the prior's depth was beyond max_depth; undefined if unknown
  torch::Tensor normal;         // [H,W,3] prior unit normal, camera frame, facing the camera; undefined if absent
  torch::Tensor semantic_prob;  // [H,W,4] class probabilities (SemanticClass order); undefined if absent
  torch::Tensor semantic_conf;  // [H,W] confidence in [0,1]; defined iff semantic_prob is
  torch::Tensor mask;           // [H,W] 1 = use pixel, 0 = ignore; undefined if absent
  // [H,W] 1 = sky (nothing there: the model keeps it empty), from sky/<stem>.png|npy or a 5th "sky"
  // class of the semantics; undefined if the priors say nothing about the sky.
  torch::Tensor sky;

  bool HasDepth() const { return depth.defined(); }
  bool HasNormal() const { return normal.defined(); }
  bool HasSemantics() const { return semantic_prob.defined(); }
  bool HasSky() const { return sky.defined(); }
};

struct PointCloud {
  std::vector<Eigen::Vector3d> xyz;
  std::vector<Eigen::Vector3f> rgb;           // [0,1]
  std::vector<std::vector<uint32_t>> tracks;  // frame indices that observe each point; empty if unknown

  size_t size() const { return xyz.size(); }
  bool HasTracks() const { return !tracks.empty(); }
};

// Atlanta world: one gravity normal n (unit); floor points satisfy n.x = floor_offset, ceiling points
// n.x = ceiling_offset. The file format (sparse/structure_normal.txt) is the reference's: 5 floats
// "nx ny nz d_f d_c", where d_c = 0 and no ceiling points mean "no ceiling".
struct AtlantaStructure {
  Eigen::Vector3d gravity_normal = Eigen::Vector3d::UnitZ();
  double floor_offset = 0;
  double ceiling_offset = 0;
  bool has_ceiling = true;
};
AtlantaStructure ReadStructureFile(const std::filesystem::path& path);
void WriteStructureFile(const std::filesystem::path& path, const AtlantaStructure& structure);

enum class DatasetLayout { kAtlasGS, kMonoSDF, kColmap };
const char* LayoutName(DatasetLayout layout);

struct Dataset {
  DatasetLayout layout = DatasetLayout::kAtlasGS;
  std::filesystem::path root;
  std::vector<Frame> frames;  // sorted by name
  PointCloud points;
  std::optional<AtlantaStructure> structure;
  // Where things came from and how they were interpreted (e.g. depth prior is metric or relative,
  // how the point cloud was obtained, the resolution factor).
  nlohmann::json metadata = nlohmann::json::object();

  int NumWithDepth() const;
  int NumWithNormal() const;
  int NumWithSemantics() const;
  // Mean camera centre and 1.1 x max distance of a camera from it (the reference's
  // getNerfppNorm: its radius scales the offset learning rate).
  Eigen::Vector3d CameraCentroid() const;
  double CameraExtent() const;
  // Axis-aligned bounds of the point cloud (min, max); zeros if empty.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> PointBounds() const;
};

}  // namespace atlasgs
