// COCO-panoptic segmentations (detectron2, Mask2Former) as the layout's classes: the 133 COCO panoptic
// categories by name, mapped to wall / floor / ceiling / other / sky with the reference's table
// (atlasgs-reference.md §1.3, its coco_to_scannet_simple.csv), and the `segments_info` JSON that
// says which category each segment id of a panoptic PNG is.
//
// One difference from the reference, on purpose: its table sends `sky-other-merged` to "wall", so
// that the Atlanta terms would pull the sky's surfels vertical; we have a sky class (train/sky.h), which
// keeps the sky empty, and send it there. The outdoor mapping (not in the reference, whose MatrixCity
// mapping is not released) also sends the ground stuff classes (road, pavement, grass, ...) to floor
// and the buildings to wall, where the indoor table has them as "other".
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

namespace atlasgs {

// How a segments_info entry numbers its category: detectron2's contiguous index 0..132 (what its
// predictors and Mask2Former's demo return) or the COCO panoptic annotation ids 1..200.
enum class CocoCategoryIds { kContiguous, kCoco };
CocoCategoryIds ParseCocoCategoryIds(const std::string& name);  // "contiguous" | "coco"

enum class CocoMapping { kIndoor, kOutdoor };
CocoMapping ParseCocoMapping(const std::string& name);  // "indoor" | "outdoor"

// Layout label values (the label PNG of the AtlasGS layout; scene/frame_priors.h).
constexpr uint8_t kWallLabel = 0, kFloorLabel = 1, kCeilingLabel = 2, kOtherLabel = 3, kSkyLabel = 4,
                  kVoidLabel = 255;

// The name of a category (e.g. "wall-other-merged"); throws for an id the convention does not have.
const std::string& CocoCategoryName(int64_t id, CocoCategoryIds ids);
// The layout label of a COCO panoptic category name; throws for a name that is not one of the 133.
uint8_t CocoClassOfName(const std::string& name, CocoMapping mapping);

// segments_info of one image: a JSON list of {"id", "category_id", ...}, or an object holding it as
// "segments_info" (COCO's per-image annotation, detectron2's saved output). A segment may name its
// category instead ("category" or "category_name"). Returns segment id -> layout label; the caller
// sends ids it does not list (0, unlabelled) to void. Errors name `path` and the entry.
std::map<int64_t, uint8_t> ReadPanopticSegments(const std::filesystem::path& path, CocoCategoryIds ids,
                                                CocoMapping mapping);

}  // namespace atlasgs
