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

// A posed image with its priors. The maps are held compactly, 25 bytes per pixel with depth, normal
// and semantic priors (7.7 MB for 640x480; 16.0 MB as float32), 27 with a mask and a sky too: the
// image and the semantics as 8-bit, the depth and the normals as float32, the masks as one byte per
// pixel. (16-bit normals, 5.8 MB, were within 1.6e-5 but flipped the outcome of a 300-iteration
// training test, Trainer.PlanesFromRenderFollowTheRenderedCeiling, so they stay float32.) The getters
// return float32 maps (a new tensor per call, except the depth and the normals, which share the
// storage: do not modify them in place); the setters take maps of any float dtype: an 8-bit image read
// from a file round-trips exactly, the probabilities and the confidence to 1/510.
struct Frame {
  std::string name;  // image file name relative to the image folder, e.g. "000000.png"
  std::string stem;  // name without folder and extension; priors are looked up by it
  Camera camera;

  // H x W = camera.intrinsics.height x width. Undefined where absent.
  torch::Tensor Image() const;         // [H,W,3] RGB in [0,1]
  torch::Tensor Depth() const;         // [H,W] prior depth (z), 0 where invalid; held as float16
  torch::Tensor DepthFar() const;      // [H,W] 1 where the prior's depth was beyond max_depth; undefined if unknown
  torch::Tensor Normal() const;        // [H,W,3] prior unit normal (or 0), camera frame, facing the camera
  torch::Tensor SemanticProb() const;  // [H,W,4] class probabilities (SemanticClass order)
  torch::Tensor SemanticConf() const;  // [H,W] confidence in [0,1]; defined iff SemanticProb is
  torch::Tensor Mask() const;          // [H,W] 1 = use pixel, 0 = ignore
  // [H,W] 1 = sky (nothing there: the model keeps it empty), from sky/<stem>.png|npy or a 5th "sky"
  // class of the semantics; undefined if the priors say nothing about the sky.
  torch::Tensor Sky() const;
  // One pixel of the image (0 <= x < W, 0 <= y < H), without converting the whole image.
  Eigen::Vector3f RgbAt(int x, int y) const;
  // One pixel of the depth prior, and of the semantic probabilities, likewise (the frame must have
  // them): the values the whole-map getters give there.
  float DepthAt(int x, int y) const;
  Eigen::Vector4f SemanticProbAt(int x, int y) const;

  // Undefined tensors clear the map. Masks keep only "> 0".
  void SetImage(const torch::Tensor& rgb);
  void SetDepth(const torch::Tensor& depth);
  void SetDepthFar(const torch::Tensor& far);
  void SetNormal(const torch::Tensor& normal);
  void SetSemantics(const torch::Tensor& prob, const torch::Tensor& conf);
  void SetMask(const torch::Tensor& mask);
  void SetSky(const torch::Tensor& sky);

  bool HasImage() const { return image_.defined(); }
  bool HasDepth() const { return depth_.defined(); }
  bool HasDepthFar() const { return depth_far_.defined(); }
  bool HasNormal() const { return normal_.defined(); }
  bool HasSemantics() const { return semantic_prob_.defined(); }
  bool HasMask() const { return mask_.defined(); }
  bool HasSky() const { return sky_.defined(); }
  // Bytes held by the maps.
  int64_t MapBytes() const;

 private:
  torch::Tensor image_;                          // uint8 [H,W,3]
  torch::Tensor depth_;                          // float16 [H,W]
  torch::Tensor normal_;                         // int16 [H,W,2], octahedral map of the direction
  torch::Tensor semantic_prob_, semantic_conf_;  // uint8 [H,W,4], [H,W], x 255
  torch::Tensor depth_far_, mask_, sky_;         // uint8 [H,W], 0 / 1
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
