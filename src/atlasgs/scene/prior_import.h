// `atlasgs priors import`: monocular priors computed elsewhere, in the files their tools write,
// turned into the AtlasGS layout's depths/<stem>.npy and normals/<stem>.png for every frame of a
// scene (matched by image stem), resized to the image.
//   depth: Depth-Anything-V2 metric `<stem>_raw_depth_meter.npy`, a generic `<stem>.npy` or
//     `<stem>_depth.npy` (metres), or a 16-bit `<stem>.png` in millimetres (ScanNet); resized with a
//     nearest-valid filter (a target pixel takes its nearest source pixel, or the nearest valid one
//     of that pixel's 3 x 3 neighbourhood, so that no invalid 0 is ever averaged into a depth);
//   normals: `<stem>.png`, `<stem>_normal.png` (RGB8) or `<stem>.npy`, `<stem>_normal.npy`
//     ((H,W,3) or (3,H,W), values in [-1, 1]), decoded by a named convention into OpenCV camera
//     normals facing the camera, then written in the AtlasGS encoding (rgb = (1 - n) / 2).
//   semantics: label images `<stem>.png` or `<stem>_seg.png` (8- or 16-bit, one channel: a
//     segmenter's class ids) mapped to wall / floor / ceiling / other / sky / void by a JSON file
//     {"<label>": "<class>", ..., "default": "<class>"} (default "other"), written as the layout's
//     label PNG (0..4, 255 void), nearest-resized; or COCO-panoptic outputs (semantic_format
//     kCocoPanoptic: `<stem>.png` of segment ids, one channel or COCO's RGB id = R + 256 G + 65536 B,
//     with `<stem>.json` or `<stem>_segments_info.json`; scene/coco_panoptic.h), segments the JSON
//     does not list (id 0) void.
// The normals are checked on the imported frames: a visible surface's normal faces the camera
// (n . view ray < 0), so a convention that makes most of them face away is reported with the fix.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "atlasgs/scene/coco_panoptic.h"

namespace atlasgs {

enum class NormalConvention {
  kAtlasGS,   // StableNormal PNGs as the reference decodes them: n = -(2 rgb - 1)
  kOmnidata,  // Omnidata / MonoSDF / DSINE-style PNGs: n = 2 rgb - 1
};
NormalConvention ParseNormalConvention(const std::string& name);  // "atlasgs" | "stablenormal" | "omnidata"
const char* ToString(NormalConvention convention);

enum class SemanticFormat { kLabelImages, kCocoPanoptic };
SemanticFormat ParseSemanticFormat(const std::string& name);  // "labels" | "coco-panoptic"

struct PriorImportOptions {
  std::filesystem::path depth_dir, normal_dir, semantic_dir;  // empty: not imported
  SemanticFormat semantic_format = SemanticFormat::kLabelImages;
  std::filesystem::path label_map;  // label images: the JSON mapping of label values to classes
  CocoCategoryIds coco_ids = CocoCategoryIds::kContiguous;  // COCO panoptic: how category_id counts
  CocoMapping coco_mapping = CocoMapping::kIndoor;
  // Metres per stored unit; <= 0: 1 for .npy, 0.001 for 16-bit PNG (millimetres).
  double depth_scale = 0;
  NormalConvention normal_convention = NormalConvention::kAtlasGS;
  bool overwrite = false;  // replace existing depths/ and normals/ files
  void Validate() const;
};

struct PriorImportResult {
  int frames = 0;
  int depth_imported = 0, normal_imported = 0, semantic_imported = 0;
  std::vector<std::string> depth_missing, normal_missing, semantic_missing;  // frame stems without a file
  // Of the imported label pixels: the share per class (wall, floor, ceiling, other, sky, void).
  std::vector<double> class_shares;
  // Of the imported normals: the fraction of valid pixels whose normal faces the camera.
  double normals_facing_camera = 0;
  std::string normal_warning;  // non-empty when most normals face away (with the fix)
};

PriorImportResult ImportPriors(const std::filesystem::path& scene, const PriorImportOptions& options);

}  // namespace atlasgs
