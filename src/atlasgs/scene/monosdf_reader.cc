// MonoSDF layout (building-blocks.md §C4): cameras.npz (world_mat_i = K * cam_from_world in the
// original metric frame, scale_mat_i = the normalisation), *_rgb.png, *_depth.npy, *_normal.npy,
// optional *_mask.npy.
//
// Conventions converted on load:
// - MonoSDF (from IDR/VolSDF) places pixel centres at integer coordinates, atlasgs at +0.5
//   (camera.h), so cx, cy gain 0.5.
// - Replica's cameras.npz keeps the 1200x680 intrinsics while its images are 384x384 centre crops
//   (MonoSDF's center_crop_for_replica). When the principal point lies outside a square image, the
//   same centre crop and resize is applied to the intrinsics, derived from the principal point
//   rather than hard-coded.
// - Normals: n = 2x - 1 (Omnidata, camera frame). Depth: Omnidata's affine-ambiguous relative depth
//   (recorded as metadata depth_prior = "relative"; the depth loss is scale-and-shift invariant).
// - Initial cloud: MonoSDF ships none. We use, in order: a COLMAP model in sparse/ or sparse/0/
//   (e.g. from `colmap point_triangulator` with these poses, as the reference's process_colmap.py
//   does), a points3D.ply beside cameras.npz, or else a seeded random cloud filling the region that
//   scale_mat declares as the scene bound (MonoSDF's normalised cube [-1,1]^3) and that at least
//   one camera sees, coloured from the images. The last is a last resort (loud warning): anchors
//   then start unstructured, as random initialisation does in 3DGS.
#include <algorithm>
#include <random>
#include <regex>

#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/scene/frame_priors.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/interrupt.h"
#include "atlasgs/util/log.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

Eigen::Matrix4d ToMatrix4(const NpyArray& a, const std::string& source) {
  ATLASGS_CHECK((a.shape == std::vector<int64_t>{4, 4}) || (a.shape == std::vector<int64_t>{3, 4}), source,
                ": expected a 4x4 or 3x4 matrix");
  std::vector<double> v = a.ToDouble();
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < a.shape[0]; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[r * 4 + c];
  ATLASGS_CHECK(m.allFinite(), source, ": has a NaN or infinite entry");
  return m;
}

// Random cloud inside the scene bound seen by at least one camera (see file comment).
PointCloud RandomCloudInBound(const Dataset& ds, const Eigen::Matrix4d& scale_mat, size_t count) {
  PointCloud cloud;
  std::mt19937 rng(0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  size_t attempts = 0;
  // At most 10 draws per point wanted: a bound the cameras see 10 % of still gives the full count, one
  // they hardly see gives fewer points instead of up to 200 draws per point, each projected into every
  // camera (fuzz-found timeouts), and under 0.5 % of the first 100k draws stops there.
  while (cloud.size() < count && attempts < count * 10) {
    if (attempts == 100000 && cloud.size() * 200 < attempts) break;
    ++attempts;
    const Eigen::Vector3d x = (scale_mat * Eigen::Vector4d(u(rng), u(rng), u(rng), 1.0)).head<3>();
    for (size_t i = 0; i < ds.frames.size(); ++i) {
      const Frame& f = ds.frames[i];
      const Eigen::Vector3d p = f.camera.Project(x);
      const auto& k = f.camera.intrinsics;
      if (p.z() > 0 && p.x() >= 0 && p.y() >= 0 && p.x() < k.width && p.y() < k.height) {
        Eigen::Vector3f rgb(0.5f, 0.5f, 0.5f);
        if (f.HasImage()) rgb = f.RgbAt(static_cast<int>(p.x()), static_cast<int>(p.y()));
        cloud.xyz.push_back(x);
        cloud.rgb.push_back(rgb);
        break;
      }
    }
  }
  return cloud;
}

}  // namespace

Dataset LoadMonoSDFDataset(const fs::path& root, const DatasetOptions& options) {
  options.Validate();
  Dataset ds;
  ds.root = root;
  ds.layout = DatasetLayout::kMonoSDF;
  const fs::path cam_path = root / "cameras.npz";
  const auto cams = ReadNpz(cam_path);

  std::vector<std::string> stems;
  for (const auto& e : fs::directory_iterator(root)) {
    const std::string name = e.path().filename().string();
    const std::string suffix = "_rgb.png";
    if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      stems.push_back(name.substr(0, name.size() - suffix.size()));
  }
  std::sort(stems.begin(), stems.end());
  ATLASGS_CHECK(!stems.empty(), root.string(), ": no *_rgb.png images (MonoSDF layout)");

  size_t n_world = 0;
  while (cams.count("world_mat_" + std::to_string(n_world))) ++n_world;
  ATLASGS_CHECK(n_world == stems.size(), cam_path.string(), ": has ", n_world, " world_mat_i entries but ",
                root.string(), " has ", stems.size(), " *_rgb.png images");
  Eigen::Matrix4d scale_mat = Eigen::Matrix4d::Identity();
  if (cams.count("scale_mat_0")) scale_mat = ToMatrix4(cams.at("scale_mat_0"), cam_path.string() + ":scale_mat_0");

  bool replica_crop = false;
  ds.frames.resize(stems.size());
  for (size_t i = 0; i < stems.size(); ++i) {
    Frame& f = ds.frames[i];
    f.stem = stems[i];
    f.name = stems[i] + "_rgb.png";
    const std::string key = "world_mat_" + std::to_string(i);
    const Eigen::Matrix4d world_mat = ToMatrix4(cams.at(key), cam_path.string() + ":" + key);
    Eigen::Matrix3d K;
    DecomposeProjectionMatrix(world_mat.topRows<3>(), &K, &f.camera.cam_from_world);
    int w = 0, h = 0;
    ReadImageSize(root / f.name, &w, &h);
    Intrinsics& k = f.camera.intrinsics;
    k.width = w;
    k.height = h;
    k.fx = K(0, 0);
    k.fy = K(1, 1);
    k.cx = K(0, 2) + 0.5;  // integer pixel centres -> atlasgs convention
    k.cy = K(1, 2) + 0.5;
    if (std::abs(K(0, 1)) > 1e-6 * K(0, 0))
      LogWarning(cam_path.string(), ":", key, ": skew ", K(0, 1), " ignored");
    const bool pp_outside = k.cx < 0 || k.cx > w || k.cy < 0 || k.cy > h;
    if (pp_outside) {
      // Centre crop of the original (2cx x 2cy) image to a square of side 2*min, then resize.
      ATLASGS_CHECK(w == h, cam_path.string(), ":", key, ": principal point (", k.cx, ", ", k.cy,
                    ") lies outside the ", w, "x", h, " image ", f.name);
      const double full_w = 2 * k.cx, full_h = 2 * k.cy, side = std::min(full_w, full_h);
      const double s = w / side;
      k.cx = (k.cx - (full_w - side) / 2) * s;
      k.cy = (k.cy - (full_h - side) / 2) * s;
      k.fx *= s;
      k.fy *= s;
      replica_crop = true;
    }
  }
  if (replica_crop)
    LogInfo(cam_path.string(), ": intrinsics describe the uncropped images; applied MonoSDF's centre crop");

  int n_depth = 0, n_normal = 0, n_mask = 0;
  for (const auto& stem : stems) {
    n_depth += fs::exists(root / (stem + "_depth.npy"));
    n_normal += fs::exists(root / (stem + "_normal.npy"));
    n_mask += fs::exists(root / (stem + "_mask.npy"));
  }
  ds.metadata["prior_files"] = {{"depth", n_depth}, {"normal", n_normal}, {"semantics", 0}, {"mask", n_mask}};

  std::vector<std::exception_ptr> errors(stems.size());
#pragma omp parallel for schedule(dynamic)
  for (size_t i = 0; i < stems.size(); ++i) {
    try {
      ThrowIfInterrupted(StrCat("loading ", root.string()));
      Frame& f = ds.frames[i];
      const int w = f.camera.intrinsics.width, h = f.camera.intrinsics.height;
      if (!options.load_images) continue;
      f.SetImage(LoadRgb(root / f.name));
      if (!options.load_priors) continue;
      const fs::path depth = root / (f.stem + "_depth.npy");
      const fs::path normal = root / (f.stem + "_normal.npy");
      const fs::path mask = root / (f.stem + "_mask.npy");
      if (fs::exists(depth)) {
        torch::Tensor far;
        f.SetDepth(LoadDepthNpy(depth, w, h, options.max_depth, &far));
        f.SetDepthFar(far);
      }
      if (fs::exists(normal)) f.SetNormal(LoadNormals(normal, w, h, NormalEncoding::kUnit));
      if (fs::exists(mask)) f.SetMask(LoadMask(mask, w, h));
      for (const char* ext : {"_sky.npy", "_sky.png"}) {  // 1 = sky (beyond the MonoSDF layout)
        const fs::path sky = root / (f.stem + ext);
        if (!f.HasSky() && fs::exists(sky)) f.SetSky(LoadMask(sky, w, h));
      }
    } catch (...) {
      errors[i] = std::current_exception();
    }
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);

  // Initial point cloud (see file comment).
  bool have_model = false;
  try {
    const fs::path sparse = FindSparseModelDir(root);
    const ColmapModel model = ReadColmapModel(sparse);
    for (const auto& [id, pt] : model.points3D) {
      ds.points.xyz.push_back(pt.xyz);
      ds.points.rgb.push_back(pt.rgb.cast<float>() / 255.0f);
    }
    ds.metadata["point_cloud"] = StrCat("COLMAP points3D from ", sparse.string(), " (", ds.points.size(), ")");
    have_model = true;
  } catch (const Error&) {
  }
  if (!have_model && fs::exists(root / "points3D.ply")) {
    ds.points = ReadPointCloudPly(root / "points3D.ply");
    ds.metadata["point_cloud"] = StrCat("points3D.ply (", ds.points.size(), ")");
  } else if (!have_model) {
    ds.points = RandomCloudInBound(ds, scale_mat, 100000);
    ATLASGS_CHECK(ds.points.size() > 0, cam_path.string(), ": no camera sees the scene bound that scale_mat_0 gives, "
                  "and there is no point cloud (sparse/ or points3D.ply): check the poses");
    ds.metadata["point_cloud"] = StrCat("random in the scale_mat bound (", ds.points.size(), ")");
    LogWarning(root.string(), ": no initial point cloud (no sparse/ model, no points3D.ply); using ",
               ds.points.size(), " random points inside the scene bound given by scale_mat. Triangulate one "
               "with COLMAP from these poses for a much better start.");
  }
  std::vector<double> s(scale_mat.data(), scale_mat.data() + 16);
  ds.metadata["scale_mat"] = s;  // column-major 4x4: normalised -> metric world
  ds.metadata["depth_prior"] = "relative";
  ds.metadata["normal_encoding"] = "2x-1";
  return ds;
}

}  // namespace atlasgs
