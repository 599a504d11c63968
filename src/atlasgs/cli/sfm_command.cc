// `atlasgs sfm <photos> -o <scene>`: an AtlasGS-layout scene from a folder of photos by COLMAP
// (poses estimated, or given with --poses), see sfm/colmap_reconstruction.h.
// `atlasgs sfm triangulate <scene>`: replaces a scene's SfM points by COLMAP's, triangulated from its
// images at its existing (fixed) poses and intrinsics, as the reference's process_colmap.py does.
// The old model folder is kept as <model>.bak (or .bak.1, ...).
#include <algorithm>
#include <iomanip>
#include <iostream>
#include <map>
#include <numeric>

#include "atlasgs/cli/command.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/sfm/colmap_reconstruction.h"
#include "atlasgs/sfm/colmap_triangulation.h"
#include "atlasgs/synth/mesh_io.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/strings.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

struct SfmArgs {
  std::string scene, work, matcher = "exhaustive";
  ColmapRunOptions options;
};

struct PhotoArgs {
  std::string photos, scene, matcher = "exhaustive", poses;
  SfmSceneOptions options;
};

void PrintStage(const SfmStageProgress& p) {
  if (p.finished)
    std::cout << "sfm:   " << std::left << std::setw(20) << p.stage << std::right << std::fixed << std::setprecision(1)
              << std::setw(8) << p.seconds << " s" << std::endl;
  else
    std::cout << "sfm: " << p.stage << " ..." << std::endl;
}

fs::path FreeBackupPath(const fs::path& dir) {
  fs::path backup = dir.string() + ".bak";
  for (int i = 1; fs::exists(backup); ++i) backup = dir.string() + ".bak." + std::to_string(i);
  return backup;
}

int RunTriangulate(const SfmArgs& a) {
  const fs::path scene = a.scene;
  const fs::path model_dir = FindSparseModelDir(scene);
  const ColmapModel old_model = ReadColmapModel(model_dir);
  std::vector<std::string> names;
  std::vector<Camera> cameras;
  for (const auto& [id, image] : old_model.images) {
    const auto cam = old_model.cameras.find(image.camera_id);
    ATLASGS_CHECK(cam != old_model.cameras.end(), model_dir.string(), ": image '", image.name, "' has no camera ",
                  image.camera_id);
    names.push_back(image.name);
    cameras.push_back({ColmapCameraToIntrinsics(cam->second, model_dir.string()), image.CamFromWorld()});
  }
  ColmapRunOptions options = a.options;
  options.matcher = ParseSfmMatcher(a.matcher);
  const fs::path work = a.work.empty() ? scene / "colmap" : fs::path(a.work);
  std::cout << "sfm: triangulating " << names.size() << " images of " << scene.string() << " at the poses of "
            << model_dir.string() << " (COLMAP work folder " << work.string() << ")" << std::endl;
  const ColmapModel model = TriangulateKnownPoses(scene / "images", names, cameras, work, options, PrintStage);

  // Written beside the old model first, so that a failed write leaves the old one in place.
  const fs::path staged = model_dir.string() + ".new";
  fs::remove_all(staged);
  WriteColmapModelBinary(staged, model);
  WriteColmapModelText(staged, model);
  WritePointsPly(staged / "points3D.ply", model);
  const fs::path backup = FreeBackupPath(model_dir);
  fs::rename(model_dir, backup);
  fs::rename(staged, model_dir);
  if (fs::exists(backup / "structure_normal.txt"))
    LogWarning(backup.string(), "/structure_normal.txt was estimated from the old points and is not carried over; ",
               "run `atlasgs structure ", scene.string(), " --write` for the new ones");

  const SfmModelStats s = ComputeSfmModelStats(model);
  std::cout << std::setprecision(2) << "sfm: " << s.num_points << " points, mean track length "
            << s.mean_track_length << ", mean reprojection error " << s.mean_reprojection_error << " px, "
            << s.images_with_points << " of " << s.num_images << " images observe points, "
            << std::setprecision(0) << s.mean_keypoints_per_image << " keypoints per image in the model\n"
            << "sfm: wrote " << model_dir.string() << " (binary, text, points3D.ply); old model in "
            << backup.string() << "\n";
  return 0;
}

int RunPhotos(const PhotoArgs& a) {
  SfmSceneOptions options = a.options;
  options.colmap.matcher = ParseSfmMatcher(a.matcher);
  options.poses = a.poses;
  options.Validate();  // before the banner, so that a bad option is the only thing said
  const fs::path scene = a.scene;
  std::cout << "sfm: a scene from the photos in " << a.photos << " -> " << scene.string()
            << (a.poses.empty() ? " (poses estimated by COLMAP's mapper, camera model " + options.camera_model + ")"
                                : " (points triangulated at the poses of " + a.poses + ")")
            << "; COLMAP's logs in " << (scene / "colmap" / "logs").string() << std::endl;
  const SfmSceneResult r = BuildSceneFromPhotos(a.photos, scene, options, PrintStage);
  WritePointsPly(r.model_dir / "points3D.ply", r.model);
  std::cout << std::setprecision(2) << "sfm: " << r.registered << " of " << r.num_photos << " photos registered";
  if (r.num_models > 1) std::cout << " (the largest of " << r.num_models << " models kept)";
  std::cout << "; " << r.stats.num_points << " points, mean track length " << r.stats.mean_track_length
            << ", mean reprojection error " << r.stats.mean_reprojection_error << " px\n";
  if (!r.unregistered.empty()) {
    LogWarning("sfm: ", r.unregistered.size(), " photos could not be registered and are not in the scene: ",
               JoinFirst(r.unregistered, 10),
               "; photos of plain walls or ceilings hold too few SIFT features to match: try --low-texture, or "
               "give the capture's own poses with --poses (docs/sfm.md)");
  }
  std::cout << "sfm: wrote " << (scene / "images").string() << " and " << r.model_dir.string()
            << " (binary, text, points3D.ply); check it with `atlasgs info " << scene.string() << "`\n";
  return 0;
}

// A model folder, or a scene whose model it is.
fs::path ModelDirOf(const fs::path& path) {
  ATLASGS_CHECK(fs::exists(path), path.string(), ": not found");
  return fs::exists(path / "images.bin") || fs::exists(path / "images.txt") ? path : FindSparseModelDir(path);
}

int RunCompare(const std::string& estimate, const std::string& reference, int worst) {
  const fs::path est_dir = ModelDirOf(estimate), ref_dir = ModelDirOf(reference);
  const ColmapModel est = ReadColmapModel(est_dir);
  const PoseComparison c = ComparePoses(est, ReadColmapModel(ref_dir));
  std::cout << std::fixed << std::setprecision(4) << "sfm compare: " << c.matched << " images in both " << est_dir.string()
            << " and " << ref_dir.string() << "; similarity scale " << c.scale << ", fitted on " << c.fitted
            << " images (those within 3x the median errors)\n"
            << "  camera centres after alignment: median " << c.MedianCentreError() << ", max " << c.MaxCentreError()
            << " (reference units)\n"
            << std::setprecision(3) << "  rotations after alignment: median " << c.MedianRotationError() << " deg, max "
            << c.MaxRotationError() << " deg\n";
  if (worst > 0) {
    // The images with the largest centre errors, with the 3D points each observes (weakly supported
    // registrations are the usual suspects).
    std::map<std::string, int> observed;
    for (const auto& [id, image] : est.images)
      observed[fs::path(image.name).filename().string()] =
          int(std::count_if(image.point3D_ids.begin(), image.point3D_ids.end(), [](int64_t p) { return p >= 0; }));
    std::vector<int> order(c.matched);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return c.centre_errors[a] > c.centre_errors[b]; });
    std::cout << "  worst images (centre error, rotation error, 3D points observed):\n";
    for (int k = 0; k < std::min(worst, c.matched); ++k) {
      const int i = order[k];
      std::cout << std::setprecision(4) << "    " << c.names[i] << "  " << c.centre_errors[i] << "  "
                << std::setprecision(3) << c.rotation_errors[i] << " deg  " << observed[c.names[i]] << "\n";
    }
  }
  return 0;
}

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<SfmArgs>();
  auto p = std::make_shared<PhotoArgs>();
  CLI::App* sfm = app.add_subcommand(
      "sfm", "Structure from motion with COLMAP (Debian package colmap): a scene from photos (atlasgs sfm <photos> "
             "-o <scene>), or SfM points at a scene's poses (atlasgs sfm triangulate <scene>)");
  sfm->require_subcommand(0, 1);
  sfm->add_option("photos", p->photos, "Folder of photos (.png, .jpg, .jpeg)");
  sfm->add_option("-o,--output", p->scene, "Scene folder to write: images/, sparse/0/, colmap/");
  sfm->add_option("--camera", p->options.camera_model, "COLMAP camera model: PINHOLE | SIMPLE_RADIAL | OPENCV")
      ->capture_default_str();
  sfm->add_flag("--per-image-cameras", p->options.per_image_cameras, "One camera per photo (several cameras or zooms)");
  sfm->add_flag("--low-texture", p->options.low_texture,
                "More SIFT features on plain surfaces (peak threshold / 3, domain-size pooling)");
  sfm->add_option("--abs-pose-max-error", p->options.abs_pose_max_error,
                  "Mapper: a view registers with 2D-3D inliers within this many px (COLMAP's default 12)")
      ->capture_default_str();
  sfm->add_option("--filter-max-error", p->options.filter_max_reproj_error,
                  "Mapper: observations beyond this many px are dropped (COLMAP's default 4)")
      ->capture_default_str();
  sfm->add_option("--init-min-inliers", p->options.init_min_num_inliers,
                  "Mapper: verified matches of the first pair, at least (COLMAP's default 100)")
      ->capture_default_str();
  sfm->add_option("--poses", p->poses, "COLMAP model (cameras, images) with the photos' known PINHOLE poses");
  sfm->add_option("--matcher", p->matcher, "exhaustive | sequential")->capture_default_str();
  sfm->add_option("--overlap", p->options.colmap.sequential_overlap, "Sequential matcher: neighbours matched per image")
      ->capture_default_str();
  sfm->add_option("--threads", p->options.colmap.num_threads, "COLMAP threads (-1: all cores)")->capture_default_str();
  sfm->add_option("--max-features", p->options.colmap.max_num_features, "SIFT features per image at most")
      ->capture_default_str();
  sfm->add_option("--colmap", p->options.colmap.colmap, "COLMAP executable")->capture_default_str();
  CLI::App* tri = sfm->add_subcommand(
      "triangulate", "Re-triangulate a scene's SfM points from its images at its existing poses (sparse/)");
  tri->add_option("scene", a->scene, "Dataset folder with images/ and sparse/")->required();
  tri->add_option("--work", a->work, "COLMAP work folder: database, logs (default <scene>/colmap)");
  tri->add_option("--matcher", a->matcher, "exhaustive | sequential")->capture_default_str();
  tri->add_option("--overlap", a->options.sequential_overlap, "Sequential matcher: neighbours matched per image")
      ->capture_default_str();
  tri->add_option("--threads", a->options.num_threads, "COLMAP threads (-1: all cores)")->capture_default_str();
  tri->add_option("--max-features", a->options.max_num_features, "SIFT features per image at most")
      ->capture_default_str();
  tri->add_option("--colmap", a->options.colmap, "COLMAP executable")->capture_default_str();
  auto cmp = std::make_shared<std::pair<std::string, std::string>>();
  auto worst = std::make_shared<int>(0);
  CLI::App* compare = sfm->add_subcommand(
      "compare", "Camera pose errors of a model against a reference model after a similarity alignment");
  compare->add_option("model", cmp->first, "Model folder (or scene) to check")->required();
  compare->add_option("--reference", cmp->second, "Reference model folder (or scene), e.g. the GT poses")->required();
  compare->add_option("--worst", *worst, "List the N images with the largest centre errors")->capture_default_str();
  return [a, p, tri, compare, cmp, worst] {
    if (tri->parsed()) return RunTriangulate(*a);
    if (compare->parsed()) return RunCompare(cmp->first, cmp->second, *worst);
    ATLASGS_CHECK(!p->photos.empty() && !p->scene.empty(),
                  "sfm: give a photo folder and the scene to write (atlasgs sfm <photos> -o <scene>), or "
                  "`atlasgs sfm triangulate <scene>`");
    return RunPhotos(*p);
  };
}
const CommandRegistration kRegistration{"sfm", &Setup};
}  // namespace
}  // namespace atlasgs
