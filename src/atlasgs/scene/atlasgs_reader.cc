// AtlasGS and plain-COLMAP layouts (atlasgs-reference.md §1.1).
#include <omp.h>

#include <algorithm>
#include <exception>
#include <map>
#include <mutex>

#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/scene/frame_priors.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/interrupt.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/strings.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

bool HasModel(const fs::path& dir) {
  return (fs::exists(dir / "cameras.bin") && fs::exists(dir / "images.bin")) ||
         (fs::exists(dir / "cameras.txt") && fs::exists(dir / "images.txt"));
}

std::string CameraSource(const fs::path& sparse) {
  return (sparse / (fs::exists(sparse / "cameras.bin") ? "cameras.bin" : "cameras.txt")).string();
}

// First existing file among `dir`/stem + each extension, or empty.
fs::path FindPrior(const fs::path& dir, const std::string& stem, std::initializer_list<const char*> exts) {
  for (const char* e : exts) {
    fs::path p = dir / (stem + e);
    if (fs::exists(p)) return p;
  }
  return {};
}

struct PriorFiles {
  fs::path depth, normal, semantics, mask, sky;
};

// Each prior's folder and the file extensions looked for, in order of preference. The three
// monocular priors' folders make a COLMAP folder an AtlasGS dataset; masks and sky alone do not.
struct PriorFolder {
  const char* name;
  std::initializer_list<const char*> extensions;
  fs::path PriorFiles::*file;
  bool marks_layout;
};
const PriorFolder kPriorFolders[] = {{"depths", {".npy"}, &PriorFiles::depth, true},
                                     {"normals", {".png", ".npy"}, &PriorFiles::normal, true},
                                     {"semantics", {".npz", ".png"}, &PriorFiles::semantics, true},
                                     {"masks", {".png", ".npy"}, &PriorFiles::mask, false},
                                     {"sky", {".png", ".npy"}, &PriorFiles::sky, false}};

// Priors are found by the image's name without its extension. Two images with one stem would share
// their priors; a prior file named for no image (a renamed image, another capture's folder) would be
// ignored without a word.
void CheckPriorNames(const fs::path& root, const std::vector<Frame>& frames) {
  std::error_code ec;
  if (std::none_of(std::begin(kPriorFolders), std::end(kPriorFolders),
                   [&](const PriorFolder& folder) { return fs::exists(root / folder.name, ec); }))
    return;
  std::map<std::string, const Frame*> by_stem;
  for (const Frame& f : frames) {
    const auto [seen, fresh] = by_stem.emplace(f.stem, &f);
    ATLASGS_CHECK(fresh, root.string(), ": images '", seen->second->name, "' and '", f.name, "' share the stem '",
                  f.stem, "', so their prior files (", f.stem, ".npy, ...) cannot be told apart; rename one");
  }
  for (const PriorFolder& prior : kPriorFolders) {
    const char* folder = prior.name;
    const fs::path dir = root / folder;
    if (!fs::exists(dir, ec)) continue;
    if (!fs::is_directory(dir, ec)) {
      LogWarning(dir.string(), ": not a folder; no ", folder, " prior is read");
      continue;
    }
    std::vector<std::string> unmatched;
    size_t files = 0;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      if (!it->is_regular_file(ec)) continue;
      ++files;
      if (!by_stem.count(it->path().stem().string())) unmatched.push_back(it->path().filename().string());
    }
    if (ec) throw Error(StrCat(dir.string(), ": cannot list the folder (", ec.message(), ")"));
    if (unmatched.empty()) continue;
    std::sort(unmatched.begin(), unmatched.end());
    LogWarning(dir.string(), ": ", unmatched.size(), " of ", files, " files match no image of the model (",
               JoinFirst(unmatched, 3), "); priors are found by the image's name without its extension");
  }
}

}  // namespace

bool HasPriorFolders(const fs::path& root) {
  return std::any_of(std::begin(kPriorFolders), std::end(kPriorFolders), [&](const PriorFolder& prior) {
    return prior.marks_layout && fs::is_directory(root / prior.name);
  });
}

fs::path FindSparseModelDir(const fs::path& root) {
  if (HasModel(root / "sparse" / "0")) return root / "sparse" / "0";
  if (HasModel(root / "sparse")) return root / "sparse";
  throw Error(StrCat((root / "sparse").string(),
                     ": no COLMAP model (expected cameras, images and points3D as .bin or .txt in sparse/ or "
                     "sparse/0/)"));
}

Dataset LoadAtlasGSDataset(const fs::path& root, const DatasetOptions& options) {
  options.Validate();
  Dataset ds;
  ds.root = root;
  const fs::path sparse = FindSparseModelDir(root);
  ColmapModel model = ReadColmapModel(sparse);
  const fs::path image_dir = root / "images";
  ATLASGS_CHECK(fs::is_directory(image_dir), image_dir.string(), ": image folder not found");

  std::vector<const ColmapImage*> images;
  for (const auto& [id, img] : model.images) images.push_back(&img);
  std::sort(images.begin(), images.end(), [](auto* a, auto* b) { return a->name < b->name; });
  ATLASGS_CHECK(!images.empty(), sparse.string(), ": the COLMAP model has no images");

  ds.layout = HasPriorFolders(root) ? DatasetLayout::kAtlasGS : DatasetLayout::kColmap;

  const size_t n = images.size();
  ds.frames.resize(n);
  std::vector<PriorFiles> priors(n);
  std::map<uint32_t, uint32_t> frame_of_image;
  const std::string cam_source = CameraSource(sparse);
  for (size_t i = 0; i < n; ++i) {
    const ColmapImage& img = *images[i];
    Frame& f = ds.frames[i];
    f.name = img.name;
    f.stem = fs::path(img.name).stem().string();
    f.camera.intrinsics = ColmapCameraToIntrinsics(model.cameras.at(img.camera_id), cam_source);
    f.camera.cam_from_world = img.CamFromWorld();
    frame_of_image[img.image_id] = static_cast<uint32_t>(i);
    const fs::path image_path = image_dir / img.name;
    ATLASGS_CHECK(fs::exists(image_path), image_path.string(), ": image listed in ", sparse.string(),
                  " (image id ", img.image_id, ") not found");
    if (options.load_priors) {
      for (const PriorFolder& prior : kPriorFolders)
        priors[i].*prior.file = FindPrior(root / prior.name, f.stem, prior.extensions);
    }
  }

  // Point cloud straight from points3D (the reference requires a points3D.ply; we do not).
  ds.points.xyz.reserve(model.points3D.size());
  for (const auto& [id, pt] : model.points3D) {
    ds.points.xyz.push_back(pt.xyz);
    ds.points.rgb.push_back(pt.rgb.cast<float>() / 255.0f);
    std::vector<uint32_t> track;
    for (const auto& t : pt.track) track.push_back(frame_of_image.at(t.image_id));
    std::sort(track.begin(), track.end());
    track.erase(std::unique(track.begin(), track.end()), track.end());
    ds.points.tracks.push_back(std::move(track));
  }
  bool any_track = false;
  for (const auto& t : ds.points.tracks) any_track |= !t.empty();
  if (!any_track) ds.points.tracks.clear();

  // The model is not needed past here: its keypoints and tracks (1.4 GB for 1,000 frames with
  // 26k observations each) are freed before the frames' maps load.
  images.clear();
  model = ColmapModel{};

  if (options.load_priors) CheckPriorNames(root, ds.frames);

  // Frames load in parallel; the first error (by frame order) is rethrown.
  std::vector<std::exception_ptr> errors(n);
#pragma omp parallel for schedule(dynamic)
  for (size_t i = 0; i < n; ++i) {
    try {
      ThrowIfInterrupted(StrCat("loading ", root.string()));
      Frame& f = ds.frames[i];
      Intrinsics& k = f.camera.intrinsics;
      const fs::path image_path = image_dir / f.name;
      int w = 0, h = 0;
      ReadImageSize(image_path, &w, &h);
      if (w != k.width || h != k.height) {
        // Images stored at another resolution than the COLMAP camera: fine if only scaled.
        ATLASGS_CHECK(std::abs(static_cast<double>(w) / h - static_cast<double>(k.width) / k.height) < 0.01,
                      image_path.string(), ": image is ", w, "x", h, " but its COLMAP camera is ", k.width, "x",
                      k.height, " (different aspect ratio; crop or re-export the model)");
        k = k.Resized(w, h);
      }
      if (!options.load_images) continue;
      f.SetImage(LoadRgb(image_path));
      const PriorFiles& p = priors[i];
      if (!p.depth.empty()) {
        torch::Tensor far;
        f.SetDepth(LoadDepthNpy(p.depth, w, h, options.max_depth, &far));
        f.SetDepthFar(far);
      }
      if (!p.normal.empty()) f.SetNormal(LoadNormals(p.normal, w, h, NormalEncoding::kNegatedUnit));
      if (!p.semantics.empty()) {
        torch::Tensor prob, conf, sky;
        LoadSemantics(p.semantics, w, h, &prob, &conf, &sky);
        f.SetSemantics(prob, conf);
        f.SetSky(sky);
      }
      if (!p.mask.empty()) f.SetMask(LoadMask(p.mask, w, h));
      // A sky mask file wins over a sky class of the semantics.
      if (!p.sky.empty()) f.SetSky(LoadMask(p.sky, w, h));
    } catch (...) {
      errors[i] = std::current_exception();
    }
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  for (const fs::path& s : {sparse / "structure_normal.txt", root / "sparse" / "structure_normal.txt"}) {
    if (fs::exists(s)) {
      ds.structure = ReadStructureFile(s);
      ds.metadata["structure_file"] = s.string();
      break;
    }
  }
  int n_depth = 0, n_normal = 0, n_sem = 0, n_mask = 0, n_sky_files = 0, n_sky = 0;
  for (const auto& f : ds.frames) n_sky += f.HasSky();
  for (const auto& p : priors) {
    n_depth += !p.depth.empty();
    n_normal += !p.normal.empty();
    n_sem += !p.semantics.empty();
    n_mask += !p.mask.empty();
    n_sky_files += !p.sky.empty();
  }
  ds.metadata["sparse_dir"] = sparse.string();
  ds.metadata["prior_files"] = {{"depth", n_depth}, {"normal", n_normal}, {"semantics", n_sem}, {"mask", n_mask}, {"sky", n_sky_files}};
  ds.metadata["frames_with_sky"] = n_sky;
  ds.metadata["depth_prior"] = "metric";  // the AtlasGS layout stores metric depth (Depth-Anything-V2 metric)
  ds.metadata["point_cloud"] = StrCat("COLMAP points3D (", ds.points.size(), " points)");
  return ds;
}

}  // namespace atlasgs
