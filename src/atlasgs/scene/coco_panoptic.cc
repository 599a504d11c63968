#include "atlasgs/scene/coco_panoptic.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <vector>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

struct Category {
  int coco_id;
  const char* name;
};

// The COCO panoptic categories in detectron2's order (its contiguous index is the position here):
// 80 things, then 53 stuff classes, with their COCO annotation ids.
constexpr Category kCategories[] = {
    {1, "person"}, {2, "bicycle"}, {3, "car"}, {4, "motorcycle"}, {5, "airplane"}, {6, "bus"}, {7, "train"},
    {8, "truck"}, {9, "boat"}, {10, "traffic light"}, {11, "fire hydrant"}, {13, "stop sign"},
    {14, "parking meter"}, {15, "bench"}, {16, "bird"}, {17, "cat"}, {18, "dog"}, {19, "horse"}, {20, "sheep"},
    {21, "cow"}, {22, "elephant"}, {23, "bear"}, {24, "zebra"}, {25, "giraffe"}, {27, "backpack"},
    {28, "umbrella"}, {31, "handbag"}, {32, "tie"}, {33, "suitcase"}, {34, "frisbee"}, {35, "skis"},
    {36, "snowboard"}, {37, "sports ball"}, {38, "kite"}, {39, "baseball bat"}, {40, "baseball glove"},
    {41, "skateboard"}, {42, "surfboard"}, {43, "tennis racket"}, {44, "bottle"}, {46, "wine glass"},
    {47, "cup"}, {48, "fork"}, {49, "knife"}, {50, "spoon"}, {51, "bowl"}, {52, "banana"}, {53, "apple"},
    {54, "sandwich"}, {55, "orange"}, {56, "broccoli"}, {57, "carrot"}, {58, "hot dog"}, {59, "pizza"},
    {60, "donut"}, {61, "cake"}, {62, "chair"}, {63, "couch"}, {64, "potted plant"}, {65, "bed"},
    {67, "dining table"}, {70, "toilet"}, {72, "tv"}, {73, "laptop"}, {74, "mouse"}, {75, "remote"},
    {76, "keyboard"}, {77, "cell phone"}, {78, "microwave"}, {79, "oven"}, {80, "toaster"}, {81, "sink"},
    {82, "refrigerator"}, {84, "book"}, {85, "clock"}, {86, "vase"}, {87, "scissors"}, {88, "teddy bear"},
    {89, "hair drier"}, {90, "toothbrush"},
    {92, "banner"}, {93, "blanket"}, {95, "bridge"}, {100, "cardboard"}, {107, "counter"}, {109, "curtain"},
    {112, "door-stuff"}, {118, "floor-wood"}, {119, "flower"}, {122, "fruit"}, {125, "gravel"}, {128, "house"},
    {130, "light"}, {133, "mirror-stuff"}, {138, "net"}, {141, "pillow"}, {144, "platform"},
    {145, "playingfield"}, {147, "railroad"}, {148, "river"}, {149, "road"}, {151, "roof"}, {154, "sand"},
    {155, "sea"}, {156, "shelf"}, {159, "snow"}, {161, "stairs"}, {166, "tent"}, {168, "towel"},
    {171, "wall-brick"}, {175, "wall-stone"}, {176, "wall-tile"}, {177, "wall-wood"}, {178, "water-other"},
    {180, "window-blind"}, {181, "window-other"}, {184, "tree-merged"}, {185, "fence-merged"},
    {186, "ceiling-merged"}, {187, "sky-other-merged"}, {188, "cabinet-merged"}, {189, "table-merged"},
    {190, "floor-other-merged"}, {191, "pavement-merged"}, {192, "mountain-merged"}, {193, "grass-merged"},
    {194, "dirt-merged"}, {195, "paper-merged"}, {196, "food-other-merged"}, {197, "building-other-merged"},
    {198, "rock-merged"}, {199, "wall-other-merged"}, {200, "rug-merged"},
};
constexpr int kNumCategories = sizeof(kCategories) / sizeof(kCategories[0]);
static_assert(kNumCategories == 133, "COCO panoptic has 133 categories");

// The reference's table (coco_to_scannet_simple.csv): everything not listed is "other"; sky is ours.
const std::map<std::string, uint8_t>& IndoorClasses() {
  static const std::map<std::string, uint8_t> m = {
      {"wall-brick", kWallLabel},      {"wall-stone", kWallLabel},        {"wall-tile", kWallLabel},
      {"wall-wood", kWallLabel},       {"wall-other-merged", kWallLabel}, {"door-stuff", kWallLabel},
      {"window-blind", kWallLabel},    {"window-other", kWallLabel},      {"mountain-merged", kWallLabel},
      {"floor-wood", kFloorLabel},     {"floor-other-merged", kFloorLabel}, {"rug-merged", kFloorLabel},
      {"ceiling-merged", kCeilingLabel}, {"sky-other-merged", kSkyLabel}};
  return m;
}

// Outdoors, the ground is the floor plane and the buildings carry the facades.
const std::map<std::string, uint8_t>& OutdoorClasses() {
  static const std::map<std::string, uint8_t> m = [] {
    std::map<std::string, uint8_t> o = IndoorClasses();
    for (const char* ground : {"road", "pavement-merged", "playingfield", "railroad", "grass-merged", "dirt-merged",
                               "sand", "gravel", "snow", "platform"})
      o[ground] = kFloorLabel;
    for (const char* building : {"building-other-merged", "house"}) o[building] = kWallLabel;
    o["mountain-merged"] = kOtherLabel;  // not a facade: no vertical plane to hold it to
    return o;
  }();
  return m;
}

const std::set<std::string>& AllNames() {
  static const std::set<std::string> s = [] {
    std::set<std::string> n;
    for (const Category& c : kCategories) n.insert(c.name);
    return n;
  }();
  return s;
}

}  // namespace

CocoCategoryIds ParseCocoCategoryIds(const std::string& name) {
  if (name == "contiguous") return CocoCategoryIds::kContiguous;
  if (name == "coco") return CocoCategoryIds::kCoco;
  throw Error(StrCat("unknown COCO category ids '", name, "' (expected contiguous or coco)"));
}

CocoMapping ParseCocoMapping(const std::string& name) {
  if (name == "indoor") return CocoMapping::kIndoor;
  if (name == "outdoor") return CocoMapping::kOutdoor;
  throw Error(StrCat("unknown COCO mapping '", name, "' (expected indoor or outdoor)"));
}

const std::string& CocoCategoryName(int64_t id, CocoCategoryIds ids) {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const Category& c : kCategories) n.push_back(c.name);
    return n;
  }();
  static const std::map<int64_t, int> by_coco_id = [] {
    std::map<int64_t, int> m;
    for (int i = 0; i < kNumCategories; ++i) m[kCategories[i].coco_id] = i;
    return m;
  }();
  if (ids == CocoCategoryIds::kContiguous) {
    ATLASGS_CHECK(id >= 0 && id < kNumCategories, "category_id ", id,
                  " is not a contiguous COCO panoptic index 0..132 (annotation ids 1..200 need --coco-ids coco)");
    return names[id];
  }
  const auto it = by_coco_id.find(id);
  ATLASGS_CHECK(it != by_coco_id.end(), "category_id ", id, " is not a COCO panoptic category id");
  return names[it->second];
}

uint8_t CocoClassOfName(const std::string& name, CocoMapping mapping) {
  ATLASGS_CHECK(AllNames().count(name), "'", name, "' is not a COCO panoptic category name");
  const auto& table = mapping == CocoMapping::kIndoor ? IndoorClasses() : OutdoorClasses();
  const auto it = table.find(name);
  return it == table.end() ? kOtherLabel : it->second;
}

std::map<int64_t, uint8_t> ReadPanopticSegments(const std::filesystem::path& path, CocoCategoryIds ids,
                                                CocoMapping mapping) {
  std::ifstream in(path);
  ATLASGS_CHECK(in.good(), path.string(), ": cannot read");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ATLASGS_CHECK(!j.is_discarded(), path.string(), ": not valid JSON");
  const nlohmann::json& list = j.is_object() && j.contains("segments_info") ? j["segments_info"] : j;
  ATLASGS_CHECK(list.is_array(), path.string(),
                ": expected a list of segments (segments_info) or an object with \"segments_info\"");
  std::map<int64_t, uint8_t> out;
  for (size_t i = 0; i < list.size(); ++i) {
    const nlohmann::json& s = list[i];
    ATLASGS_CHECK(s.is_object() && s.contains("id") && s["id"].is_number_integer(), path.string(), ": segment ", i,
                  " has no integer \"id\"");
    const int64_t id = s["id"].get<int64_t>();
    try {
      std::string name;
      if (s.contains("category") && s["category"].is_string())
        name = s["category"].get<std::string>();
      else if (s.contains("category_name") && s["category_name"].is_string())
        name = s["category_name"].get<std::string>();
      else if (s.contains("category_id") && s["category_id"].is_number_integer())
        name = CocoCategoryName(s["category_id"].get<int64_t>(), ids);
      else
        throw Error("it has neither an integer \"category_id\" nor a \"category\" name");
      out[id] = CocoClassOfName(name, mapping);
    } catch (const Error& e) {
      throw Error(StrCat(path.string(), ": segment ", i, " (id ", id, "): ", e.what()));
    }
  }
  return out;
}

}  // namespace atlasgs
