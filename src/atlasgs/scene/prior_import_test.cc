#include "atlasgs/scene/prior_import.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/scene/frame_priors.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

constexpr int kW = 32, kH = 24;

// A two-frame AtlasGS-layout scene (images/a.png, images/b.png, sparse/0) without priors.
fs::path TwoFrameScene(const fs::path& dir) {
  fs::create_directories(dir / "images");
  ColmapModel m;
  m.cameras[1] = {1, "PINHOLE", kW, kH, {30, 30, 16, 12}};
  for (uint32_t i = 1; i <= 2; ++i) {
    ColmapImage image;
    image.image_id = i;
    image.camera_id = 1;
    image.name = i == 1 ? "a.png" : "b.png";
    image.tvec = Eigen::Vector3d(0.1 * i, 0, 0);
    m.images[i] = image;
    WritePng(dir / "images" / image.name, ImageU8{kW, kH, 3, std::vector<uint8_t>(kW * kH * 3, 100)});
  }
  for (uint64_t p = 1; p <= 5; ++p) {
    ColmapPoint3D point;
    point.point3D_id = p;
    point.xyz = Eigen::Vector3d(0.1 * p, 0.2, 2.0);
    m.points3D[p] = point;
  }
  WriteColmapModelBinary(dir / "sparse" / "0", m);
  return dir;
}

TEST(PriorImport, DepthFromDepthAnythingNpyAndMillimetrePng) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = TwoFrameScene(dir / "scene");
  fs::create_directories(dir / "da");
  // a: Depth-Anything metric output at twice the image size, with a hole (0) and a NaN.
  std::vector<float> da(2 * kW * 2 * kH);
  for (int y = 0; y < 2 * kH; ++y)
    for (int x = 0; x < 2 * kW; ++x) da[y * 2 * kW + x] = 1.0f + 0.01f * x + 0.1f * y;
  da[(2 * 5 + 1) * 2 * kW + 2 * 7 + 1] = 0;    // the source pixel under target (7, 5)
  da[(2 * 9 + 1) * 2 * kW + 2 * 3 + 1] = NAN;  // under target (3, 9)
  WriteNpy(dir / "da" / "a_raw_depth_meter.npy", NpyArray::FromFloat({2 * kH, 2 * kW}, da.data()));
  // b: a 16-bit PNG in millimetres at the image size.
  std::vector<uint16_t> mm(kW * kH);
  for (int i = 0; i < kW * kH; ++i) mm[i] = uint16_t(1500 + i);
  WritePngGrey16(dir / "da" / "b.png", kW, kH, mm);

  PriorImportOptions o;
  o.depth_dir = dir / "da";
  const PriorImportResult r = ImportPriors(scene, o);
  EXPECT_EQ(r.frames, 2);
  EXPECT_EQ(r.depth_imported, 2);
  EXPECT_TRUE(r.depth_missing.empty());
  const torch::Tensor a = LoadDepthNpy(scene / "depths/a.npy", kW, kH, 20);
  // Target (x, y) samples source (2x + 1, 2y + 1).
  EXPECT_NEAR(a[0][0].item<float>(), 1.0f + 0.01f + 0.1f, 1e-6);
  EXPECT_NEAR(a[10][20].item<float>(), 1.0f + 0.01f * 41 + 0.1f * 21, 1e-5);
  // The hole takes the nearest valid neighbour of its source pixel, never 0.
  const float hole = a[5][7].item<float>(), nan_hole = a[9][3].item<float>();
  EXPECT_GT(hole, 0);
  // A neighbour within one source pixel: at most 0.01 + 0.1 away.
  EXPECT_NEAR(hole, 1.0f + 0.01f * 15 + 0.1f * 11, 0.1101);
  EXPECT_NEAR(nan_hole, 1.0f + 0.01f * 7 + 0.1f * 19, 0.1101);
  const torch::Tensor b = LoadDepthNpy(scene / "depths/b.npy", kW, kH, 20);
  EXPECT_NEAR(b[0][0].item<float>(), 1.5f, 1e-6);
  EXPECT_NEAR(b[2][3].item<float>(), (1500 + 2 * kW + 3) / 1000.0f, 1e-6);

  // Not again without --overwrite; an 8-bit PNG is not taken for millimetres.
  EXPECT_THROW_WITH(ImportPriors(scene, o), "depths/a.npy: exists");
  fs::create_directories(dir / "eight");
  WritePng(dir / "eight" / "a.png", ImageU8{kW, kH, 1, std::vector<uint8_t>(kW * kH, 9)});
  o.depth_dir = dir / "eight";
  o.overwrite = true;
  EXPECT_THROW_WITH(ImportPriors(scene, o), "not a 16-bit PNG");
}

TEST(PriorImport, NormalsByConventionAndTheFacingCheck) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = TwoFrameScene(dir / "scene");
  fs::create_directories(dir / "omni");
  // Omnidata encoding (n = 2 rgb - 1) of a surface facing the camera, tilted: n = (0.6, 0, -0.8).
  const Eigen::Vector3f n(0.6f, 0.0f, -0.8f);
  ImageU8 png{kW / 2, kH / 2, 3, std::vector<uint8_t>(kW / 2 * kH / 2 * 3)};
  for (int y = 0; y < kH / 2; ++y)
    for (int x = 0; x < kW / 2; ++x)
      for (int c = 0; c < 3; ++c) png.at(x, y, c) = uint8_t(std::lround((n[c] + 1) * 127.5f));
  WritePng(dir / "omni" / "a_normal.png", png);
  // b as an (3,H,W) npy in [-1, 1], same convention.
  std::vector<float> npy(3 * kW * kH);
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < kW * kH; ++i) npy[c * kW * kH + i] = n[c];
  WriteNpy(dir / "omni" / "b.npy", NpyArray::FromFloat({3, kH, kW}, npy.data()));

  PriorImportOptions o;
  o.normal_dir = dir / "omni";
  o.normal_convention = NormalConvention::kOmnidata;
  PriorImportResult r = ImportPriors(scene, o);
  EXPECT_EQ(r.normal_imported, 2);
  EXPECT_NEAR(r.normals_facing_camera, 1.0, 1e-9);
  EXPECT_TRUE(r.normal_warning.empty()) << r.normal_warning;
  for (const char* stem : {"a", "b"}) {
    const torch::Tensor t = LoadNormals(scene / "normals" / (std::string(stem) + ".png"), kW, kH, NormalEncoding::kNegatedUnit);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(t[7][9][c].item<float>(), n[c], 0.01) << stem << " " << c;
  }
  // Read with the wrong convention the normals face away, and the warning names the fix.
  o.normal_convention = NormalConvention::kAtlasGS;
  o.overwrite = true;
  r = ImportPriors(scene, o);
  EXPECT_NEAR(r.normals_facing_camera, 0.0, 1e-9);
  EXPECT_NE(r.normal_warning.find("--normal-convention omnidata"), std::string::npos) << r.normal_warning;

  // A frame without a file is listed; out-of-range npy values are refused.
  fs::remove(dir / "omni" / "a_normal.png");
  std::vector<float> big(3 * kW * kH, 3.0f);
  WriteNpy(dir / "omni" / "b.npy", NpyArray::FromFloat({kH, kW, 3}, big.data()));
  EXPECT_THROW_WITH(ImportPriors(scene, o), "outside [-1, 1]");
  fs::remove(dir / "omni" / "b.npy");
  r = ImportPriors(scene, o);
  EXPECT_EQ(r.normal_missing, (std::vector<std::string>{"a", "b"}));
  EXPECT_THROW_WITH(ParseNormalConvention("dsine"), "unknown normal convention 'dsine'");
  const PriorImportOptions nothing;
  EXPECT_THROW_WITH(ImportPriors(scene, nothing), "give --depth, --normal and/or --semantic");
}

// A segmenter's label images (8-bit for a, 16-bit for b) mapped to our classes by a JSON file.
TEST(PriorImport, SemanticLabelsThroughALabelMap) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = TwoFrameScene(dir / "scene");
  fs::create_directories(dir / "seg");
  // a at half size: left half label 1 (wall), right half 4 (floor), the top row 0 (void), one pixel 9 (unmapped).
  ImageU8 a{kW / 2, kH / 2, 1, std::vector<uint8_t>(kW / 2 * kH / 2)};
  for (int y = 0; y < kH / 2; ++y)
    for (int x = 0; x < kW / 2; ++x) a.at(x, y, 0) = y == 0 ? 0 : x < kW / 4 ? 1 : 4;
  a.at(5, 5, 0) = 9;
  WritePng(dir / "seg" / "a.png", a);
  // b, 16-bit, at the image size: ceiling (300) above, sky (301) below.
  std::vector<uint16_t> b(kW * kH);
  for (int i = 0; i < kW * kH; ++i) b[i] = i < kW * kH / 2 ? 300 : 301;
  WritePngGrey16(dir / "seg" / "b_seg.png", kW, kH, b);
  std::ofstream(dir / "map.json") << R"({"0": "void", "1": "wall", "4": "floor", "300": "ceiling", "301": "sky",
                                        "default": "other"})";
  PriorImportOptions o;
  o.semantic_dir = dir / "seg";
  o.label_map = dir / "map.json";
  const PriorImportResult r = ImportPriors(scene, o);
  EXPECT_EQ(r.semantic_imported, 2);
  ASSERT_EQ(r.class_shares.size(), 6u);
  torch::Tensor prob, conf, sky;
  LoadSemantics(scene / "semantics/a.png", kW, kH, &prob, &conf, &sky);
  EXPECT_EQ(prob[5][3].argmax().item<int64_t>(), 0);   // wall
  EXPECT_EQ(prob[5][20].argmax().item<int64_t>(), 1);  // floor
  EXPECT_EQ(prob[10][10].argmax().item<int64_t>(), 3); // label 9: the default, other
  EXPECT_NEAR(conf[0][4].item<float>(), 0.1f, 1e-6);   // void: other at the reader's void confidence
  EXPECT_NEAR(conf[5][3].item<float>(), 1.0f, 1e-6);
  torch::Tensor prob_b, conf_b, sky_b;
  LoadSemantics(scene / "semantics/b.png", kW, kH, &prob_b, &conf_b, &sky_b);
  EXPECT_EQ(prob_b[2][2].argmax().item<int64_t>(), 2);  // ceiling
  ASSERT_TRUE(sky_b.defined());
  EXPECT_EQ(sky_b[20][2].item<float>(), 1.0f);
  EXPECT_EQ(sky_b[2][2].item<float>(), 0.0f);

  std::ofstream(dir / "bad.json") << R"({"1": "roof"})";
  o.label_map = dir / "bad.json";
  o.overwrite = true;
  EXPECT_THROW_WITH(ImportPriors(scene, o), "unknown class 'roof'");
  std::ofstream(dir / "bad2.json") << R"({"one": "wall"})";
  o.label_map = dir / "bad2.json";
  EXPECT_THROW_WITH(ImportPriors(scene, o), "key 'one' is neither a label value");
  o.label_map.clear();
  EXPECT_THROW_WITH(ImportPriors(scene, o), "--semantic needs --label-map");
}

// detectron2's contiguous index of a COCO panoptic category name.
int ContiguousId(const std::string& name) {
  for (int i = 0; i < 133; ++i)
    if (CocoCategoryName(i, CocoCategoryIds::kContiguous) == name) return i;
  ADD_FAILURE() << name;
  return -1;
}

TEST(CocoPanoptic, CategoryTableAndTheReferenceMapping) {
  EXPECT_EQ(CocoCategoryName(0, CocoCategoryIds::kContiguous), "person");
  EXPECT_EQ(CocoCategoryName(79, CocoCategoryIds::kContiguous), "toothbrush");  // the last thing
  EXPECT_EQ(CocoCategoryName(80, CocoCategoryIds::kContiguous), "banner");      // the first stuff class
  EXPECT_EQ(CocoCategoryName(132, CocoCategoryIds::kContiguous), "rug-merged");
  EXPECT_EQ(CocoCategoryName(200, CocoCategoryIds::kCoco), "rug-merged");
  EXPECT_EQ(CocoCategoryName(199, CocoCategoryIds::kCoco), "wall-other-merged");
  EXPECT_EQ(CocoCategoryName(1, CocoCategoryIds::kCoco), "person");
  EXPECT_THROW_WITH(CocoCategoryName(12, CocoCategoryIds::kCoco), "12 is not a COCO panoptic category id");
  EXPECT_THROW_WITH(CocoCategoryName(133, CocoCategoryIds::kContiguous), "need --coco-ids coco");
  // The reference's table (atlasgs-reference.md 1.3), but sky to our sky class.
  for (const char* wall : {"wall-brick", "wall-stone", "wall-tile", "wall-wood", "wall-other-merged", "door-stuff",
                           "window-blind", "window-other", "mountain-merged"})
    EXPECT_EQ(CocoClassOfName(wall, CocoMapping::kIndoor), kWallLabel) << wall;
  for (const char* floor : {"floor-wood", "floor-other-merged", "rug-merged"})
    EXPECT_EQ(CocoClassOfName(floor, CocoMapping::kIndoor), kFloorLabel) << floor;
  EXPECT_EQ(CocoClassOfName("ceiling-merged", CocoMapping::kIndoor), kCeilingLabel);
  EXPECT_EQ(CocoClassOfName("sky-other-merged", CocoMapping::kIndoor), kSkyLabel);
  for (const char* other : {"road", "building-other-merged", "roof", "chair", "table-merged"})
    EXPECT_EQ(CocoClassOfName(other, CocoMapping::kIndoor), kOtherLabel) << other;
  // Outdoors the ground is floor and the buildings are walls.
  EXPECT_EQ(CocoClassOfName("road", CocoMapping::kOutdoor), kFloorLabel);
  EXPECT_EQ(CocoClassOfName("pavement-merged", CocoMapping::kOutdoor), kFloorLabel);
  EXPECT_EQ(CocoClassOfName("building-other-merged", CocoMapping::kOutdoor), kWallLabel);
  EXPECT_EQ(CocoClassOfName("car", CocoMapping::kOutdoor), kOtherLabel);
  EXPECT_THROW_WITH(CocoClassOfName("wall", CocoMapping::kIndoor), "'wall' is not a COCO panoptic category name");
}

// Files as detectron2 / Mask2Former write them: a segment-id PNG (COCO's RGB encoding, or one
// channel) and its segments_info JSON.
TEST(PriorImport, CocoPanopticSegmentsByCategory) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = TwoFrameScene(dir / "scene");
  fs::create_directories(dir / "pan1");
  // a, RGB ids at half size: id 5 on the left (wall-other-merged), id 300 = (44, 1, 0) on the right
  // (floor-wood), id 70000 = (112, 17, 1) in the top row (sky), id 0 at one pixel, id 9 (not listed) at another.
  ImageU8 a{kW / 2, kH / 2, 3, std::vector<uint8_t>(kW / 2 * kH / 2 * 3)};
  auto put = [&](int x, int y, int64_t id) {
    for (int c = 0; c < 3; ++c) a.at(x, y, c) = uint8_t((id >> (8 * c)) & 255);
  };
  for (int y = 0; y < kH / 2; ++y)
    for (int x = 0; x < kW / 2; ++x) put(x, y, y == 0 ? 70000 : x < kW / 4 ? 5 : 300);
  put(3, 5, 0);
  put(12, 8, 9);
  WritePng(dir / "pan1" / "a.png", a);
  std::ofstream(dir / "pan1" / "a.json")
      << "[{\"id\": 5, \"isthing\": false, \"category_id\": " << ContiguousId("wall-other-merged")
      << "}, {\"id\": 300, \"isthing\": false, \"category_id\": " << ContiguousId("floor-wood")
      << "}, {\"id\": 70000, \"category_id\": " << ContiguousId("sky-other-merged") << "}]";
  PriorImportOptions o;
  o.semantic_dir = dir / "pan1";
  o.semantic_format = SemanticFormat::kCocoPanoptic;
  const PriorImportResult r = ImportPriors(scene, o);
  EXPECT_EQ(r.semantic_imported, 1);
  EXPECT_EQ(r.semantic_missing, std::vector<std::string>{"b"});
  torch::Tensor prob, conf, sky;
  LoadSemantics(scene / "semantics/a.png", kW, kH, &prob, &conf, &sky);
  EXPECT_EQ(prob[5][3].argmax().item<int64_t>(), 0);   // wall
  EXPECT_EQ(prob[5][20].argmax().item<int64_t>(), 1);  // floor
  ASSERT_TRUE(sky.defined());
  EXPECT_EQ(sky[0][10].item<float>(), 1.0f);
  EXPECT_EQ(sky[5][3].item<float>(), 0.0f);
  EXPECT_NEAR(conf[10][6].item<float>(), 0.1f, 1e-6);   // id 0: void
  EXPECT_NEAR(conf[16][24].item<float>(), 0.1f, 1e-6);  // id 9, not in the JSON: void
  EXPECT_NEAR(conf[5][3].item<float>(), 1.0f, 1e-6);

  // b, one-channel ids with COCO annotation ids in an object holding segments_info, outdoors: road
  // (149) below, a building (197) above, and a segment that names its category.
  fs::create_directories(dir / "pan2");
  ImageU8 b{kW, kH, 1, std::vector<uint8_t>(kW * kH)};
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) b.at(x, y, 0) = y < kH / 2 ? 2 : x < 4 ? 3 : 1;
  WritePng(dir / "pan2" / "b.png", b);
  std::ofstream(dir / "pan2" / "b_segments_info.json")
      << R"({"file_name": "b.png", "segments_info": [{"id": 1, "category_id": 149}, {"id": 2, "category_id": 197},
             {"id": 3, "category": "car"}]})";
  o.semantic_dir = dir / "pan2";
  o.coco_ids = CocoCategoryIds::kCoco;
  o.coco_mapping = CocoMapping::kOutdoor;
  EXPECT_EQ(ImportPriors(scene, o).semantic_imported, 1);
  torch::Tensor prob_b, conf_b, sky_b;
  LoadSemantics(scene / "semantics/b.png", kW, kH, &prob_b, &conf_b, &sky_b);
  EXPECT_EQ(prob_b[2][10].argmax().item<int64_t>(), 0);   // building: wall
  EXPECT_EQ(prob_b[20][10].argmax().item<int64_t>(), 1);  // road: floor
  EXPECT_EQ(prob_b[20][1].argmax().item<int64_t>(), 3);   // car: other

  // Bad input names the file and the segment.
  o.overwrite = true;
  o.coco_ids = CocoCategoryIds::kContiguous;
  EXPECT_THROW_WITH(ImportPriors(scene, o), "b_segments_info.json: segment 0 (id 1): category_id 149 is not a contiguous");
  std::ofstream(dir / "pan2" / "b_segments_info.json") << R"([{"id": 1}])";
  EXPECT_THROW_WITH(ImportPriors(scene, o), "segment 0 (id 1): it has neither an integer \"category_id\"");
  std::ofstream(dir / "pan2" / "b_segments_info.json") << "{not json";
  EXPECT_THROW_WITH(ImportPriors(scene, o), "b_segments_info.json: not valid JSON");
  fs::remove(dir / "pan2" / "b_segments_info.json");
  EXPECT_THROW_WITH(ImportPriors(scene, o), "b.png: no b.json or b_segments_info.json beside it");
  o.label_map = dir / "pan2" / "b.png";
  EXPECT_THROW_WITH(ImportPriors(scene, o), "--label-map is for label images");
}

}  // namespace
}  // namespace atlasgs
