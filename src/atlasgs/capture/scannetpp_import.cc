#include "atlasgs/capture/scannetpp_import.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>

#include "atlasgs/capture/import_common.h"
#include "atlasgs/capture/undistort.h"
#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  ATLASGS_CHECK(in.good(), path.string(), ": cannot open");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ATLASGS_CHECK(!j.is_discarded(), path.string(), ": not valid JSON");
  return j;
}

int ClassOfLabel(std::string label) {
  std::transform(label.begin(), label.end(), label.begin(), [](unsigned char c) { return std::tolower(c); });
  if (label == "wall") return 0;
  if (label == "floor") return 1;
  if (label == "ceiling") return 2;
  return 3;
}

// The iPhone depth (16-bit mm, its own resolution, aligned with the distorted colour image)
// resampled into the undistorted colour camera, nearest.
std::vector<float> UndistortDepth(const GreyLevels16& depth_mm, const DistortedCamera& colour,
                                  const Intrinsics& target) {
  const int dw = depth_mm.width, dh = depth_mm.height;
  std::vector<float> out(static_cast<size_t>(target.width) * target.height, 0.f);
  const double sx = static_cast<double>(dw) / colour.width, sy = static_cast<double>(dh) / colour.height;
  for (int y = 0; y < target.height; ++y)
    for (int x = 0; x < target.width; ++x) {
      const Eigen::Vector2d src = colour.Distort({(x + 0.5 - target.cx) / target.fx, (y + 0.5 - target.cy) / target.fy});
      const int u = static_cast<int>(std::floor(src.x() * sx)), v = static_cast<int>(std::floor(src.y() * sy));
      if (u >= 0 && v >= 0 && u < dw && v < dh)
        out[static_cast<size_t>(y) * target.width + x] = depth_mm.levels[static_cast<size_t>(v) * dw + u] * 0.001f;
    }
  return out;
}

}  // namespace

void ScanNetppImportOptions::Validate() const {
  ATLASGS_CHECK(device == "dslr" || device == "iphone", "import scannetpp: device must be dslr or iphone, got '",
                device, "'");
  ATLASGS_CHECK(frame_skip >= 1, "import scannetpp: frame_skip must be >= 1, got ", frame_skip);
  ATLASGS_CHECK(max_frames >= 0, "import scannetpp: max_frames must be >= 0, got ", max_frames);
  ATLASGS_CHECK(!sensor_depth_priors || device == "iphone",
                "import scannetpp: only the iPhone has depth maps (--sensor-depth with --device iphone)");
}

std::vector<uint8_t> ScanNetppFaceClasses(const fs::path& segments, const fs::path& annotations, size_t num_vertices,
                                          const std::vector<Eigen::Vector3i>& triangles) {
  const nlohmann::json seg = ReadJson(segments);
  ATLASGS_CHECK(seg.contains("segIndices") && seg["segIndices"].is_array(), segments.string(),
                ": no \"segIndices\" array (one segment id per mesh vertex)");
  const auto& ids = seg["segIndices"];
  ATLASGS_CHECK(ids.size() == num_vertices, segments.string(), ": ", ids.size(), " segment ids for a mesh of ",
                num_vertices, " vertices (not the same mesh?)");
  const nlohmann::json anno = ReadJson(annotations);
  ATLASGS_CHECK(anno.contains("segGroups") && anno["segGroups"].is_array(), annotations.string(),
                ": no \"segGroups\" array");
  std::map<int64_t, int> class_of_segment;
  for (const auto& g : anno["segGroups"]) {
    ATLASGS_CHECK(g.is_object() && g.contains("label") && g["label"].is_string() && g.contains("segments") &&
                      g["segments"].is_array(),
                  annotations.string(), ": a segGroup without a \"label\" string and a \"segments\" array");
    const int c = ClassOfLabel(g["label"].get<std::string>());
    for (const auto& s : g["segments"]) {
      ATLASGS_CHECK(s.is_number_integer(), annotations.string(), ": a segment id that is not an integer");
      class_of_segment[s.get<int64_t>()] = c;
    }
  }
  std::vector<int> classes(num_vertices, 3);
  for (size_t v = 0; v < num_vertices; ++v) {
    ATLASGS_CHECK(ids[v].is_number_integer(), segments.string(), ": segIndices[", v, "] is not an integer");
    const auto it = class_of_segment.find(ids[v].get<int64_t>());
    if (it != class_of_segment.end()) classes[v] = it->second;
  }
  return FaceClassesFromVertices(classes, triangles);
}

ScanNetppImportResult ImportScanNetpp(const fs::path& scene, const fs::path& out, const ScanNetppImportOptions& o,
                                      const std::function<void(size_t, size_t)>& progress) {
  o.Validate();
  const fs::path device = scene / o.device;
  ATLASGS_CHECK(fs::is_directory(device), device.string(), ": not found (expected a ScanNet++ scene folder with ",
                o.device, "/colmap and its images)");
  const fs::path image_dir = !o.images.empty() ? o.images
                             : o.device == "dslr" ? device / "resized_images"
                                                  : device / "rgb";
  ATLASGS_CHECK(fs::is_directory(image_dir), image_dir.string(), ": image folder not found",
                o.device == "iphone" ? " (ScanNet++ ships iphone/rgb.mkv: extract its frames to iphone/rgb first)" : "");
  const ColmapModel model = ReadColmapModel(device / "colmap");
  ATLASGS_CHECK(o.overwrite || (!fs::exists(out / "sparse") && !fs::exists(out / "images")), out.string(),
                ": already holds a scene (images/ or sparse/); choose another folder or overwrite");
  ScanNetppImportResult result;
  result.images_in_model = model.images.size();

  // The undistorted camera of each device camera.
  std::map<uint32_t, DistortedCamera> distorted;
  ColmapModel written;
  for (const auto& [id, cam] : model.cameras) {
    const DistortedCamera d = DistortedCamera::FromColmap(cam, (device / "colmap").string());
    const Intrinsics k = UndistortedIntrinsics(d);
    distorted.emplace(id, d);
    written.cameras[id] = ColmapCamera{id, "PINHOLE", static_cast<uint64_t>(k.width), static_cast<uint64_t>(k.height),
                                       {k.fx, k.fy, k.cx, k.cy}};
    if (result.camera_models.find(cam.model) == std::string::npos)
      result.camera_models += (result.camera_models.empty() ? "" : ", ") + cam.model;
  }
  // Every frame_skip-th image by name, thinned to max_frames.
  std::vector<const ColmapImage*> by_name;
  for (const auto& [id, im] : model.images) by_name.push_back(&im);
  std::sort(by_name.begin(), by_name.end(), [](const ColmapImage* a, const ColmapImage* b) { return a->name < b->name; });
  std::vector<size_t> kept;
  for (size_t i = 0; i < by_name.size(); i += static_cast<size_t>(o.frame_skip)) kept.push_back(i);
  kept = ThinEvenly(kept, o.max_frames);
  ATLASGS_CHECK(!kept.empty(), (device / "colmap").string(), ": the model has no images");

  CreateFolders(out / "images");
  CreateFolders(out / "sparse" / "0");
  for (size_t n = 0; n < kept.size(); ++n) {
    const ColmapImage& src = *by_name[kept[n]];
    const fs::path path = image_dir / src.name;
    ATLASGS_CHECK(fs::exists(path), path.string(), ": image of the COLMAP model not found");
    const DistortedCamera& d = distorted.at(src.camera_id);
    const Intrinsics k = UndistortedIntrinsics(d);
    const std::string stem = fs::path(src.name).stem().string();
    ColmapImage im;
    im.image_id = src.image_id;
    im.camera_id = src.camera_id;
    im.qvec = src.qvec;
    im.tvec = src.tvec;
    int w = 0, h = 0;
    ReadImageSize(path, &w, &h);
    ATLASGS_CHECK(w == d.width && h == d.height, path.string(), ": ", w, " x ", h, " pixels, but its camera ",
                  src.camera_id, " in ", (device / "colmap").string(), " is ", d.width, " x ", d.height);
    if (d.IsPinhole()) {
      im.name = stem + fs::path(src.name).extension().string();
      WriteFileBytesAtomic(out / "images" / im.name, ReadFileBytes(path));
    } else {
      std::vector<uint8_t> valid;
      const ImageU8 undistorted = UndistortImage(ReadImage(path, 3), d, k, &valid);
      im.name = stem + ".jpg";
      WriteFileBytesAtomic(out / "images" / im.name, EncodeJpeg(undistorted, 95));
      ++result.frames_undistorted;
      if (std::find(valid.begin(), valid.end(), 0) != valid.end()) {
        CreateFolders(out / "masks");
        for (uint8_t& v : valid) v = v ? 255 : 0;
        WritePng(out / "masks" / (stem + ".png"), ImageU8{k.width, k.height, 1, valid});
        ++result.frames_with_mask;
      }
    }
    if (o.sensor_depth_priors) {
      const fs::path dp = device / "depth" / (stem + ".png");
      if (!fs::exists(dp)) {
        result.warnings.push_back(StrCat(dp.string(), ": no depth map for ", src.name));
      } else {
        const GreyLevels16 mm = ReadGreyLevels(dp);
        ATLASGS_CHECK(mm.bits == 16, dp.string(), ": not a 16-bit PNG (ScanNet++ stores the depth in millimetres)");
        CreateFolders(out / "depths");
        const std::vector<float> z = UndistortDepth(mm, d, k);
        WriteNpy(out / "depths" / (stem + ".npy"), NpyArray::FromFloat({k.height, k.width}, z.data()));
        ++result.depth_written;
      }
    }
    written.images.emplace(im.image_id, im);
    if (progress) progress(n + 1, kept.size());
  }
  // Points with the keypoints of the kept images, re-projected into the undistorted cameras.
  for (const auto& [id, p] : model.points3D) {
    ColmapPoint3D q = p;
    q.track.clear();
    for (const ColmapTrackElement& t : p.track) {
      auto it = written.images.find(t.image_id);
      if (it == written.images.end()) continue;
      ColmapImage& im = it->second;
      const Camera cam{UndistortedIntrinsics(distorted.at(im.camera_id)), im.CamFromWorld()};
      const Eigen::Vector3d x = cam.Project(p.xyz);
      if (x.z() <= 0) continue;
      q.track.push_back({im.image_id, static_cast<uint32_t>(im.xys.size())});
      im.xys.emplace_back(x.x(), x.y());
      im.point3D_ids.push_back(static_cast<int64_t>(id));
    }
    if (!q.track.empty()) written.points3D.emplace(id, std::move(q));
  }
  result.points = written.points3D.size();
  if (result.points == 0)
    result.warnings.push_back(StrCat((device / "colmap").string(), ": no 3D point is seen by a kept image; "
                                     "training needs an initial cloud"));
  WriteColmapModelBinary(out / "sparse" / "0", written);
  result.frames_written = kept.size();

  const fs::path mesh_path = scene / "scans" / "mesh_aligned_0.05.ply";
  if (fs::exists(mesh_path)) {
    const TriangleMesh mesh = ReadMeshPly(mesh_path);
    std::vector<uint8_t> faces;
    const fs::path seg = scene / "scans" / "segments.json", anno = scene / "scans" / "segments_anno.json";
    if (fs::exists(seg) && fs::exists(anno))
      faces = ScanNetppFaceClasses(seg, anno, mesh.vertices.size(), mesh.triangles);
    result.label_shares = WriteGt(out, mesh, faces);
    result.wrote_mesh = true;
    result.wrote_labels = !faces.empty();
  } else {
    result.warnings.push_back(StrCat(mesh_path.string(), ": not found; the scene gets no GT mesh"));
  }
  return result;
}

}  // namespace atlasgs
