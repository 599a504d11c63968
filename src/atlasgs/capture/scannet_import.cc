#include "atlasgs/capture/scannet_import.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "atlasgs/capture/import_common.h"
#include "atlasgs/capture/scannet_sens.h"
#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/scene/ply_reader.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

// ScanNet's intrinsics follow OpenCV (pixel centres at integers); COLMAP's and atlasgs' pixel (i, j)
// spans [i, i + 1], so the principal point moves by half a pixel.
Intrinsics ToIntrinsics(const Eigen::Matrix4d& k, int width, int height) {
  return Intrinsics{width, height, k(0, 0), k(1, 1), k(0, 2) + 0.5, k(1, 2) + 0.5};
}

bool IsIdentity(const Eigen::Matrix4d& m) { return (m - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff() < 1e-4; }

// A pose ScanNet stores as camera_to_world; false for the invalid (-inf) ones and non-rigid matrices.
bool ToCamFromWorld(const SensFrameRecord& f, Rigid3* cam_from_world) {
  if (!f.HasValidPose()) return false;
  const Eigen::Matrix3d r = f.camera_to_world.topLeftCorner<3, 3>();
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 || r.determinant() < 0)
    return false;
  Rigid3 world_from_cam;
  // Re-orthonormalised: float storage leaves ~1e-7 of skew, which the quaternion would carry.
  world_from_cam.rotation = Eigen::Quaterniond(r).normalized().toRotationMatrix();
  world_from_cam.translation = f.camera_to_world.topRightCorner<3, 1>();
  *cam_from_world = world_from_cam.Inverse();
  return true;
}

// The frames to write: every skip-th with a valid pose, thinned evenly to max_frames.
std::vector<size_t> SelectFrames(const std::vector<SensFrameRecord>& frames, const ScanNetImportOptions& o,
                                 size_t* invalid) {
  std::vector<size_t> kept;
  *invalid = 0;
  Rigid3 unused;
  for (size_t i = 0; i < frames.size(); ++i) {
    const bool valid = ToCamFromWorld(frames[i], &unused);
    *invalid += valid ? 0 : 1;
    if (valid && i % static_cast<size_t>(o.frame_skip) == 0) kept.push_back(i);
  }
  return ThinEvenly(kept, o.max_frames);
}

// Voxel centroids of the back-projected sensor depth, with up to kMaxTrack observing frames each.
class PointAccumulator {
 public:
  static constexpr int kMaxTrack = 8;
  explicit PointAccumulator(double voxel) : voxel_(voxel) {}

  void Add(const Eigen::Vector3d& x, const Eigen::Vector3d& rgb, uint32_t image_id, const Eigen::Vector2d& pixel) {
    const Eigen::Vector3d q = (x / voxel_).array().floor();
    const int64_t key = ((static_cast<int64_t>(q.x()) & 0x1FFFFF) << 42) | ((static_cast<int64_t>(q.y()) & 0x1FFFFF) << 21) |
                        (static_cast<int64_t>(q.z()) & 0x1FFFFF);
    auto [it, fresh] = cells_.try_emplace(key);
    Cell& c = it->second;
    if (fresh) order_.push_back(key);
    c.sum += x;
    c.rgb += rgb;
    ++c.count;
    if (c.track.size() < kMaxTrack &&
        std::none_of(c.track.begin(), c.track.end(), [&](const auto& t) { return t.first == image_id; }))
      c.track.emplace_back(image_id, pixel);
  }

  // Into `model`: one point per cell (in the order the cells were first seen), the keypoints of its
  // track appended to the images.
  void WriteTo(ColmapModel* model) const {
    uint64_t id = 1;
    for (int64_t key : order_) {
      const Cell& c = cells_.at(key);
      ColmapPoint3D p;
      p.point3D_id = id;
      p.xyz = c.sum / c.count;
      const Eigen::Vector3d rgb = (c.rgb / c.count * 255.0).array().round().min(255.0).max(0.0);
      p.rgb = rgb.cast<uint8_t>();
      for (const auto& [image_id, pixel] : c.track) {
        ColmapImage& im = model->images.at(image_id);
        p.track.push_back({image_id, static_cast<uint32_t>(im.xys.size())});
        im.xys.push_back(pixel);
        im.point3D_ids.push_back(static_cast<int64_t>(id));
      }
      model->points3D.emplace(id, std::move(p));
      ++id;
    }
  }
  size_t size() const { return cells_.size(); }

 private:
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero(), rgb = Eigen::Vector3d::Zero();
    int count = 0;
    std::vector<std::pair<uint32_t, Eigen::Vector2d>> track;
  };
  double voxel_;
  std::unordered_map<int64_t, Cell> cells_;
  std::vector<int64_t> order_;
};

// A depth pixel on a depth edge (a neighbour more than 5 % nearer or farther) is left out: the
// sensor's "flying pixels" there lie between the two surfaces.
bool OnDepthEdge(const std::vector<float>& d, int w, int h, int x, int y) {
  const float z = d[static_cast<size_t>(y) * w + x];
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int u = x + dx, v = y + dy;
      if (u < 0 || v < 0 || u >= w || v >= h) continue;
      const float n = d[static_cast<size_t>(v) * w + u];
      if (n <= 0 || std::abs(n - z) > 0.05f * z) return true;
    }
  return false;
}

// The sensor depth resampled to the colour camera (same centre, other intrinsics): each colour pixel
// takes the depth pixel its ray passes through (nearest).
std::vector<float> DepthAtColour(const std::vector<float>& depth, const Intrinsics& kd, const Intrinsics& kc) {
  std::vector<float> out(static_cast<size_t>(kc.width) * kc.height, 0.f);
  for (int y = 0; y < kc.height; ++y) {
    const int yd = static_cast<int>(std::floor((y + 0.5 - kc.cy) / kc.fy * kd.fy + kd.cy));
    if (yd < 0 || yd >= kd.height) continue;
    for (int x = 0; x < kc.width; ++x) {
      const int xd = static_cast<int>(std::floor((x + 0.5 - kc.cx) / kc.fx * kd.fx + kd.cx));
      if (xd >= 0 && xd < kd.width) out[static_cast<size_t>(y) * kc.width + x] = depth[static_cast<size_t>(yd) * kd.width + xd];
    }
  }
  return out;
}

void ImportGt(const ScanNetImportOptions& o, const fs::path& out, ScanNetImportResult* result) {
  const TriangleMesh mesh = ReadMeshPly(o.mesh);
  std::vector<uint8_t> faces;
  if (!o.labels.empty()) {
    const PlyContents labelled = ParsePly(ReadFileBytes(o.labels), o.labels.string());
    ATLASGS_CHECK(!labelled.vertex_labels.empty(), o.labels.string(),
                  ": no vertex property 'label' (expected ScanNet's *_vh_clean_2.labels.ply)");
    ATLASGS_CHECK(labelled.vertex_labels.size() == mesh.vertices.size(), o.labels.string(), ": ",
                  labelled.vertex_labels.size(), " labelled vertices, but the mesh ", o.mesh.string(), " has ",
                  mesh.vertices.size(), " (not the same scan?)");
    std::vector<int> classes(mesh.vertices.size());
    for (size_t v = 0; v < classes.size(); ++v) classes[v] = Nyu40ToClass(labelled.vertex_labels[v]);
    faces = FaceClassesFromVertices(classes, mesh.triangles);
  }
  result->label_shares = WriteGt(out, mesh, faces);
  result->wrote_mesh = true;
  result->wrote_labels = !faces.empty();
}

}  // namespace

void ScanNetImportOptions::Validate() const {
  ATLASGS_CHECK(frame_skip >= 1, "import scannet: frame_skip must be >= 1, got ", frame_skip);
  ATLASGS_CHECK(max_frames >= 0, "import scannet: max_frames must be >= 0, got ", max_frames);
  ATLASGS_CHECK(point_voxel > 0 && std::isfinite(point_voxel), "import scannet: point_voxel must be > 0, got ",
                point_voxel);
  ATLASGS_CHECK(point_stride >= 1, "import scannet: point_stride must be >= 1, got ", point_stride);
  ATLASGS_CHECK(min_depth >= 0 && max_depth > min_depth, "import scannet: need 0 <= min_depth < max_depth, got ",
                min_depth, " and ", max_depth);
  ATLASGS_CHECK(labels.empty() || !mesh.empty(), "import scannet: labels need the mesh they label (--mesh)");
}

int Nyu40ToClass(int64_t nyu40) {
  switch (nyu40) {
    case 1: return 0;   // wall
    case 2: return 1;   // floor
    case 22: return 2;  // ceiling
    default: return 3;
  }
}

ScanNetImportResult ImportScanNetSens(const fs::path& sens, const fs::path& out, const ScanNetImportOptions& o,
                                      const std::function<void(size_t, size_t)>& progress) {
  o.Validate();
  SensReader reader(sens);
  const SensHeader& h = reader.header();
  ATLASGS_CHECK(o.overwrite || (!fs::exists(out / "sparse") && !fs::exists(out / "images")), out.string(),
                ": already holds a scene (images/ or sparse/); choose another folder or overwrite");
  ScanNetImportResult result;
  result.frames_in_file = reader.frames().size();
  if (!IsIdentity(h.extrinsic_color) || !IsIdentity(h.extrinsic_depth))
    result.warnings.push_back(StrCat(sens.string(), ": the colour or depth extrinsics are not the identity; ScanNet's "
                                     "are, and they are ignored (the poses are taken for both cameras)"));
  const std::vector<size_t> selected = SelectFrames(reader.frames(), o, &result.frames_invalid_pose);
  ATLASGS_CHECK(!selected.empty(), sens.string(), ": no frame with a valid pose among ", result.frames_in_file,
                " (", result.frames_invalid_pose, " invalid)");
  const Intrinsics kc = ToIntrinsics(h.intrinsic_color, h.color_width, h.color_height);
  const Intrinsics kd = ToIntrinsics(h.intrinsic_depth, h.depth_width, h.depth_height);
  CreateFolders(out / "images");
  CreateFolders(out / "sparse" / "0");
  if (o.sensor_depth_priors) CreateFolders(out / "depths");

  ColmapModel model;
  model.cameras[1] = ColmapCamera{1, "PINHOLE", static_cast<uint64_t>(kc.width), static_cast<uint64_t>(kc.height),
                                  {kc.fx, kc.fy, kc.cx, kc.cy}};
  PointAccumulator points(o.point_voxel);
  const char* ext = h.color_compression == SensColorCompression::kJpeg ? ".jpg" : ".png";
  for (size_t n = 0; n < selected.size(); ++n) {
    const size_t i = selected[n];
    const std::string stem = std::to_string(i);
    const uint32_t image_id = static_cast<uint32_t>(n + 1);
    Camera cam{kc, {}};
    ToCamFromWorld(reader.frames()[i], &cam.cam_from_world);
    ColmapImage im;
    im.image_id = image_id;
    im.camera_id = 1;
    im.name = stem + ext;
    im.qvec = cam.cam_from_world.QuaternionWxyz();
    im.tvec = cam.cam_from_world.translation;
    model.images.emplace(image_id, im);

    std::vector<uint8_t> stored;
    const ImageU8 colour = reader.Color(i, &stored);
    if (h.color_compression == SensColorCompression::kRaw) WritePng(out / "images" / im.name, colour);
    else WriteFileBytesAtomic(out / "images" / im.name, stored);

    const std::vector<uint16_t> units = reader.DepthUnits(i);
    std::vector<float> depth(units.size());
    for (size_t p = 0; p < units.size(); ++p) {
      const float z = units[p] / h.depth_shift;
      depth[p] = z >= o.min_depth && z <= o.max_depth ? z : 0.f;
    }
    const Rigid3 world_from_cam = cam.cam_from_world.Inverse();
    for (int y = 0; y < kd.height; y += o.point_stride)
      for (int x = 0; x < kd.width; x += o.point_stride) {
        const float z = depth[static_cast<size_t>(y) * kd.width + x];
        if (z <= 0 || OnDepthEdge(depth, kd.width, kd.height, x, y)) continue;
        const Eigen::Vector3d in_cam((x + 0.5 - kd.cx) / kd.fx * z, (y + 0.5 - kd.cy) / kd.fy * z, z);
        const Eigen::Vector2d pc(in_cam.x() / z * kc.fx + kc.cx, in_cam.y() / z * kc.fy + kc.cy);
        const int u = static_cast<int>(std::floor(pc.x())), v = static_cast<int>(std::floor(pc.y()));
        if (u < 0 || v < 0 || u >= kc.width || v >= kc.height) continue;
        const Eigen::Vector3d rgb(colour.at(u, v, 0) / 255.0, colour.at(u, v, 1) / 255.0, colour.at(u, v, 2) / 255.0);
        points.Add(world_from_cam * in_cam, rgb, image_id, pc);
      }
    if (o.sensor_depth_priors) {
      const std::vector<float> prior = DepthAtColour(depth, kd, kc);
      WriteNpy(out / "depths" / (stem + ".npy"), NpyArray::FromFloat({kc.height, kc.width}, prior.data()));
    }
    if (progress) progress(n + 1, selected.size());
  }
  points.WriteTo(&model);
  WriteColmapModelBinary(out / "sparse" / "0", model);
  result.frames_written = selected.size();
  result.points = points.size();
  if (!o.mesh.empty()) ImportGt(o, out, &result);
  return result;
}

}  // namespace atlasgs
