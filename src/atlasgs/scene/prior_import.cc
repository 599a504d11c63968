#include "atlasgs/scene/prior_import.h"

#include <stb/stb_image.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;

NormalConvention ParseNormalConvention(const std::string& name) {
  if (name == "atlasgs" || name == "stablenormal") return NormalConvention::kAtlasGS;
  if (name == "omnidata") return NormalConvention::kOmnidata;
  throw Error(StrCat("unknown normal convention '", name, "' (expected atlasgs, stablenormal or omnidata)"));
}

const char* ToString(NormalConvention convention) {
  return convention == NormalConvention::kOmnidata ? "omnidata" : "atlasgs";
}

SemanticFormat ParseSemanticFormat(const std::string& name) {
  if (name == "labels") return SemanticFormat::kLabelImages;
  if (name == "coco-panoptic") return SemanticFormat::kCocoPanoptic;
  throw Error(StrCat("unknown semantic format '", name, "' (expected labels or coco-panoptic)"));
}

void PriorImportOptions::Validate() const {
  ATLASGS_CHECK(!depth_dir.empty() || !normal_dir.empty() || !semantic_dir.empty(),
                "priors import: give --depth, --normal and/or --semantic");
  const bool coco = semantic_format == SemanticFormat::kCocoPanoptic;
  ATLASGS_CHECK(semantic_dir.empty() || coco || !label_map.empty(),
                "priors import: --semantic needs --label-map (a JSON mapping of label values to classes), or "
                "--semantic-format coco-panoptic");
  ATLASGS_CHECK(!coco || label_map.empty(),
                "priors import: --label-map is for label images; COCO panoptic segments map by category");
  ATLASGS_CHECK(label_map.empty() || fs::is_regular_file(label_map), label_map.string(), ": label map not found");
  for (const auto& dir : {depth_dir, normal_dir, semantic_dir})
    ATLASGS_CHECK(dir.empty() || fs::is_directory(dir), dir.string(), ": folder not found");
  ATLASGS_CHECK(std::isfinite(depth_scale), "priors import: --depth-scale must be finite");
}

namespace {

// A single-channel float map, row-major.
struct Map {
  int width = 0, height = 0;
  std::vector<float> v;
  float at(int x, int y) const { return v[size_t(y) * width + x]; }
};

// (H,W), (H,W,1) or (1,H,W) -> Map; (H,W,3) / (3,H,W) -> three maps (channel-last order).
std::vector<Map> MapsFromNpy(const NpyArray& a, int channels, const fs::path& path) {
  std::vector<int64_t> s = a.shape;
  const std::vector<float> f = a.ToFloat();
  std::vector<Map> out(channels);
  bool channel_first = false;
  if (s.size() == 3 && s[2] == channels) {
  } else if (s.size() == 3 && s[0] == channels) {
    channel_first = true;
  } else if (!(channels == 1 && s.size() == 2)) {
    throw Error(StrCat(path.string(), ": expected an (H,W", channels == 1 ? "" : ",3", ") array, got shape ",
                       s.size() ? std::to_string(s[0]) : "", s.size() > 1 ? "x" + std::to_string(s[1]) : "",
                       s.size() > 2 ? "x" + std::to_string(s[2]) : ""));
  }
  const int h = int(channel_first ? s[1] : s[0]), w = int(channel_first ? s[2] : s[1]);
  ATLASGS_CHECK(h > 0 && w > 0, path.string(), ": empty array");
  for (int c = 0; c < channels; ++c) {
    out[c] = {w, h, std::vector<float>(size_t(w) * h)};
    for (size_t i = 0; i < size_t(w) * h; ++i)
      out[c].v[i] = channel_first ? f[size_t(c) * w * h + i] : f[i * channels + c];
  }
  return out;
}

// A one-channel PNG (8 or 16 bit) as its grey levels. `only_16_bit` (the reason): an 8-bit file is
// refused with it.
Map GreyLevels(const fs::path& path, const char* only_16_bit = nullptr) {
  const GreyLevels16 g = ReadGreyLevels(path);
  ATLASGS_CHECK(!only_16_bit || g.bits == 16, path.string(), ": not a 16-bit PNG (", only_16_bit, ")");
  return {g.width, g.height, std::vector<float>(g.levels.begin(), g.levels.end())};
}

bool ValidDepth(float d) { return std::isfinite(d) && d > 0; }

// The source pixel (along one axis) under the centre of target pixel `i`.
int SourcePixel(int i, int target_size, int source_size) {
  return std::min(source_size - 1, int((i + 0.5) * source_size / target_size));
}

void CheckNotThere(const fs::path& path, bool overwrite) {
  ATLASGS_CHECK(overwrite || !fs::exists(path), path.string(), ": exists (pass --overwrite to replace it)");
}

// Nearest-valid resize: the source pixel under the target pixel's centre, or else the valid pixel
// of its 3 x 3 neighbourhood nearest to that centre; 0 when there is none.
std::vector<float> ResizeNearestValid(const Map& m, int width, int height) {
  std::vector<float> out(size_t(width) * height, 0.0f);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double sx = (x + 0.5) * m.width / width, sy = (y + 0.5) * m.height / height;
      const int ix = SourcePixel(x, width, m.width), iy = SourcePixel(y, height, m.height);
      float best = m.at(ix, iy);
      if (!ValidDepth(best)) {
        double best_d2 = 1e30;
        best = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int qx = ix + dx, qy = iy + dy;
            if (qx < 0 || qy < 0 || qx >= m.width || qy >= m.height || !ValidDepth(m.at(qx, qy))) continue;
            const double d2 = (qx + 0.5 - sx) * (qx + 0.5 - sx) + (qy + 0.5 - sy) * (qy + 0.5 - sy);
            if (d2 < best_d2) best_d2 = d2, best = m.at(qx, qy);
          }
      }
      out[size_t(y) * width + x] = best;
    }
  return out;
}

fs::path FirstExisting(const fs::path& dir, const std::vector<std::string>& names) {
  for (const auto& n : names)
    if (fs::is_regular_file(dir / n)) return dir / n;
  return {};
}

// Camera-frame normals (OpenCV axes, facing the camera) of a normal file, resized (nearest) to the image.
std::vector<Eigen::Vector3f> LoadForeignNormals(const fs::path& path, NormalConvention convention, int width,
                                                int height) {
  std::vector<Map> ch(3);
  if (path.extension() == ".npy") {
    ch = MapsFromNpy(ReadNpy(path), 3, path);
    for (const auto& m : ch)
      for (float v : m.v)
        ATLASGS_CHECK(!std::isfinite(v) || std::abs(v) <= 1.01f, path.string(), ": normal component ", v,
                      " outside [-1, 1]");
  } else {
    const ImageU8 img = ReadImage(path, 3);
    for (int c = 0; c < 3; ++c) {
      ch[c] = {img.width, img.height, std::vector<float>(size_t(img.width) * img.height)};
      for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) ch[c].v[size_t(y) * img.width + x] = 2.0f * img.at(x, y, c) / 255.0f - 1;
    }
  }
  const float sign = convention == NormalConvention::kAtlasGS ? -1.0f : 1.0f;
  std::vector<Eigen::Vector3f> out(size_t(width) * height, Eigen::Vector3f(0, 0, -1));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int ix = SourcePixel(x, width, ch[0].width), iy = SourcePixel(y, height, ch[0].height);
      Eigen::Vector3f n(ch[0].at(ix, iy), ch[1].at(ix, iy), ch[2].at(ix, iy));
      n *= sign;
      if (n.allFinite() && n.norm() > 0.1f) out[size_t(y) * width + x] = n.normalized();
    }
  return out;
}

// A label or segment-id PNG: one channel (8 or 16 bit) as its values; with `rgb_ids`, three or four
// 8-bit channels as COCO panoptic's RGB id R + 256 G + 65536 B (else their grey levels, as before).
std::vector<int64_t> SegmentIds(const fs::path& path, bool rgb_ids, int* width, int* height) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path);
  int w = 0, h = 0, c = 0;
  ATLASGS_CHECK(stbi_info_from_memory(bytes.data(), int(bytes.size()), &w, &h, &c), path.string(),
                ": cannot decode: ", stbi_failure_reason());
  std::vector<int64_t> ids;
  if (c < 3 || !rgb_ids) {
    const Map m = GreyLevels(path);
    *width = m.width;
    *height = m.height;
    ids.assign(m.v.begin(), m.v.end());
    return ids;
  }
  const ImageU8 img = ReadImage(path, 3);
  *width = img.width;
  *height = img.height;
  ids.resize(size_t(img.width) * img.height);
  for (size_t i = 0; i < ids.size(); ++i)
    ids[i] = img.pixels[3 * i] + 256 * int64_t(img.pixels[3 * i + 1]) + 65536 * int64_t(img.pixels[3 * i + 2]);
  return ids;
}

// Our label values, by class name (the layout's label PNG: wall 0, floor 1, ceiling 2, other 3, sky 4, void 255).
uint8_t ClassLabel(const std::string& name, const fs::path& source) {
  static const std::map<std::string, uint8_t> kClasses = {{"wall", 0}, {"floor", 1}, {"ceiling", 2},
                                                          {"other", 3}, {"sky", 4}, {"void", kVoidLabel}};
  const auto it = kClasses.find(name);
  ATLASGS_CHECK(it != kClasses.end(), source.string(), ": unknown class '", name,
                "' (expected wall, floor, ceiling, other, sky or void)");
  return it->second;
}

struct LabelMap {
  std::map<int64_t, uint8_t> labels;
  uint8_t fallback = 3;  // other
  uint8_t operator()(int64_t v) const {
    const auto it = labels.find(v);
    return it == labels.end() ? fallback : it->second;
  }
};

LabelMap ReadLabelMap(const fs::path& path) {
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ATLASGS_CHECK(!j.is_discarded() && j.is_object(), path.string(),
                ": not a JSON object {\"<label>\": \"<class>\", ..., \"default\": \"<class>\"}");
  LabelMap m;
  for (const auto& [key, value] : j.items()) {
    ATLASGS_CHECK(value.is_string(), path.string(), ": the class of '", key, "' must be a string");
    const uint8_t label = ClassLabel(value.get<std::string>(), path);
    if (key == "default") {
      m.fallback = label;
      continue;
    }
    size_t used = 0;
    int64_t v = -1;
    try {
      v = std::stoll(key, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    ATLASGS_CHECK(used == key.size() && v >= 0 && v < 65536, path.string(), ": key '", key,
                  "' is neither a label value 0..65535 nor \"default\"");
    m.labels[v] = label;
  }
  return m;
}

}  // namespace

PriorImportResult ImportPriors(const fs::path& scene, const PriorImportOptions& options) {
  options.Validate();
  DatasetOptions dopt;
  dopt.load_priors = false;
  const Dataset ds = LoadDataset(scene, dopt);
  ATLASGS_CHECK(ds.layout != DatasetLayout::kMonoSDF, scene.string(),
                ": a MonoSDF scene keeps its priors as <stem>_depth.npy / _normal.npy; import into an AtlasGS-layout "
                "scene (images/, sparse/)");
  PriorImportResult r;
  r.frames = int(ds.frames.size());
  const fs::path depth_out = scene / "depths", normal_out = scene / "normals";
  int64_t facing = 0, counted = 0;
  const bool coco = options.semantic_format == SemanticFormat::kCocoPanoptic;
  const LabelMap label_map =
      options.semantic_dir.empty() || coco ? LabelMap{} : ReadLabelMap(options.label_map);
  std::vector<int64_t> class_pixels(6, 0);
  const fs::path semantic_out = scene / "semantics";
  for (const Frame& f : ds.frames) {
    const Intrinsics& k = f.camera.intrinsics;
    if (!options.depth_dir.empty()) {
      const fs::path src = FirstExisting(options.depth_dir, {f.stem + "_raw_depth_meter.npy", f.stem + ".npy",
                                                             f.stem + "_depth.npy", f.stem + ".png"});
      if (src.empty()) {
        r.depth_missing.push_back(f.stem);
      } else {
        const fs::path dst = depth_out / (f.stem + ".npy");
        CheckNotThere(dst, options.overwrite);
        const bool png = src.extension() == ".png";
        Map m = png ? GreyLevels(src, "depth PNGs hold millimetres in 16 bits, as ScanNet's")
                    : MapsFromNpy(ReadNpy(src), 1, src)[0];
        const double scale = options.depth_scale > 0 ? options.depth_scale : png ? 0.001 : 1.0;
        for (float& v : m.v) v = ValidDepth(v) ? float(v * scale) : 0.0f;
        const std::vector<float> d = ResizeNearestValid(m, k.width, k.height);
        CreateFolders(depth_out);
        WriteNpy(dst, NpyArray::FromFloat({k.height, k.width}, d.data()));
        ++r.depth_imported;
      }
    }
    if (!options.semantic_dir.empty()) {
      const fs::path src = FirstExisting(options.semantic_dir, {f.stem + ".png", f.stem + "_seg.png"});
      const fs::path segments =
          coco ? FirstExisting(options.semantic_dir, {f.stem + ".json", f.stem + "_segments_info.json"}) : fs::path();
      if (src.empty()) {
        r.semantic_missing.push_back(f.stem);
      } else {
        ATLASGS_CHECK(!coco || !segments.empty(), src.string(), ": no ", f.stem, ".json or ", f.stem,
                      "_segments_info.json beside it (the segments' categories)");
        const fs::path dst = semantic_out / (f.stem + ".png");
        CheckNotThere(dst, options.overwrite);
        CheckNotThere(semantic_out / (f.stem + ".npz"), options.overwrite);
        LabelMap frame_map = label_map;
        if (coco) {
          frame_map.labels = ReadPanopticSegments(segments, options.coco_ids, options.coco_mapping);
          frame_map.fallback = kVoidLabel;  // id 0 and unlisted segments: unlabelled
        }
        int sw = 0, sh = 0;
        const std::vector<int64_t> ids = SegmentIds(src, coco, &sw, &sh);
        ImageU8 out{k.width, k.height, 1, std::vector<uint8_t>(size_t(k.width) * k.height)};
        for (int y = 0; y < k.height; ++y)
          for (int x = 0; x < k.width; ++x) {
            const int ix = SourcePixel(x, k.width, sw), iy = SourcePixel(y, k.height, sh);
            const uint8_t c = frame_map(ids[size_t(iy) * sw + ix]);
            out.at(x, y, 0) = c;
            ++class_pixels[c == kVoidLabel ? 5 : c];
          }
        CreateFolders(semantic_out);
        fs::remove(semantic_out / (f.stem + ".npz"));  // the reader would take an npz first
        WritePng(dst, out);
        ++r.semantic_imported;
      }
    }
    if (!options.normal_dir.empty()) {
      const fs::path src = FirstExisting(options.normal_dir, {f.stem + ".png", f.stem + "_normal.png", f.stem + ".npy",
                                                              f.stem + "_normal.npy"});
      if (src.empty()) {
        r.normal_missing.push_back(f.stem);
        continue;
      }
      const fs::path dst = normal_out / (f.stem + ".png");
      CheckNotThere(dst, options.overwrite);
      const std::vector<Eigen::Vector3f> n = LoadForeignNormals(src, options.normal_convention, k.width, k.height);
      ImageU8 img{k.width, k.height, 3, std::vector<uint8_t>(size_t(k.width) * k.height * 3)};
      for (int y = 0; y < k.height; ++y)
        for (int x = 0; x < k.width; ++x) {
          const Eigen::Vector3f& v = n[size_t(y) * k.width + x];
          for (int c = 0; c < 3; ++c) img.at(x, y, c) = uint8_t(std::clamp(std::lround((1 - v[c]) * 127.5f), 0L, 255L));
          // Facing the camera: n . ray < 0 for the ray through the pixel centre.
          if (x % 4 == 0 && y % 4 == 0) {
            const Eigen::Vector3f ray(float((x + 0.5 - k.cx) / k.fx), float((y + 0.5 - k.cy) / k.fy), 1.0f);
            facing += v.dot(ray) < 0;
            ++counted;
          }
        }
      CreateFolders(normal_out);
      WritePng(dst, img);
      ++r.normal_imported;
    }
  }
  int64_t labelled = 0;
  for (int64_t n : class_pixels) labelled += n;
  if (labelled > 0)
    for (int64_t n : class_pixels) r.class_shares.push_back(double(n) / labelled);
  if (counted > 0) {
    r.normals_facing_camera = double(facing) / counted;
    if (r.normals_facing_camera < 0.5) {
      const char* other = options.normal_convention == NormalConvention::kAtlasGS ? "omnidata" : "atlasgs";
      r.normal_warning = StrCat("priors import: only ", std::lround(100 * r.normals_facing_camera),
                                " % of the imported normals face the camera with --normal-convention ",
                                ToString(options.normal_convention), "; the files look like the other convention: "
                                "run again with --normal-convention ", other, " --overwrite");
    }
  }
  return r;
}

}  // namespace atlasgs
