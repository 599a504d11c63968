// `atlasgs sfm triangulate <scene>`: replaces a scene's SfM points by COLMAP's, triangulated from its
// images at its existing (fixed) poses and intrinsics, as the reference's process_colmap.py does.
// The old model folder is kept as <model>.bak (or .bak.1, ...).
#include <iomanip>
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/sfm/colmap_triangulation.h"
#include "atlasgs/synth/mesh_io.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

struct SfmArgs {
  std::string scene, work, matcher = "exhaustive";
  ColmapRunOptions options;
};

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
  const ColmapModel model = TriangulateKnownPoses(scene / "images", names, cameras, work, options,
                                                  [](const SfmStageProgress& p) {
                                                    if (p.finished)
                                                      std::cout << "sfm:   " << std::left << std::setw(20) << p.stage
                                                                << std::right << std::fixed << std::setprecision(1)
                                                                << std::setw(8) << p.seconds << " s" << std::endl;
                                                  });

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

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<SfmArgs>();
  CLI::App* sfm = app.add_subcommand("sfm", "Structure from motion with COLMAP (Debian package colmap)");
  sfm->require_subcommand(1);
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
  return [a, tri] {
    if (!tri->parsed()) return 2;
    return RunTriangulate(*a);
  };
}
const CommandRegistration kRegistration{"sfm", &Setup};
}  // namespace
}  // namespace atlasgs
