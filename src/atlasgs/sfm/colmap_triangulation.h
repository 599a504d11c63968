// SfM points from images with known cameras, by running COLMAP (Debian's colmap 3.8, CPU only) as
// the reference's process_colmap.py does:
//   1. feature_extractor: SIFT, PINHOLE cameras with the given intrinsics (one COLMAP camera per
//      distinct intrinsics), only the listed images;
//   2. exhaustive_matcher (or sequential_matcher for long sequences): matching + geometric
//      verification;
//   3. a COLMAP model with the known cameras and poses and no points, under the image and camera ids
//      that feature_extractor stored in database.db (read back with SQLite);
//   4. point_triangulator with poses and intrinsics held fixed; the result is read back.
// The cloud is kept as COLMAP makes it: no outlier filtering, so it has the sparsity and the far
// outliers of a real capture. Every stage's stdout + stderr is in <work_dir>/logs/<stage>.log.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/colmap_io.h"

namespace atlasgs {

enum class SfmMatcher { kExhaustive, kSequential };
const char* ToString(SfmMatcher matcher);
SfmMatcher ParseSfmMatcher(const std::string& name);  // "exhaustive" | "sequential"

struct ColmapRunOptions {
  // The COLMAP executable: a name looked up on $PATH, or a path.
  std::string colmap = "colmap";
  // Threads for SIFT extraction, matching and triangulation; -1 = all cores (COLMAP's default).
  int num_threads = -1;
  // Exhaustive matches every pair (n^2/2; fine up to a few hundred images). Sequential matches each
  // image with the `sequential_overlap` next ones in image-name order, for long video-like captures.
  SfmMatcher matcher = SfmMatcher::kExhaustive;
  int sequential_overlap = 10;
  // SiftExtraction.max_image_size / max_num_features (COLMAP's defaults).
  int max_image_size = 3200;
  int max_num_features = 8192;

  void Validate() const;  // throws atlasgs::Error naming the bad option
};

// One stage of the run: reported when it starts (finished = false, seconds = 0) and when it ends.
struct SfmStageProgress {
  std::string stage;  // "feature_extractor", "exhaustive_matcher", "input_model", "point_triangulator"
  bool finished = false;
  double seconds = 0;
};
using SfmProgressCallback = std::function<void(const SfmStageProgress&)>;

// Triangulates SfM points for `image_names` (file names relative to `image_dir`) whose cameras are
// `cameras` (same order; intrinsics must match the image sizes; COLMAP's pixel convention, as
// scene/camera.h). `work_dir` receives database.db, image_list*.txt, input_model/, triangulated/
// (COLMAP's binary output) and logs/; its earlier database and models are replaced.
// Returns the triangulated model: its image and camera ids are COLMAP's (match images by name), its
// poses and intrinsics are the given ones, every image holds all its SIFT keypoints with the
// point3D id of those that were triangulated.
// Throws atlasgs::Error when colmap is missing (asks for ./run setup), when a stage fails (naming the
// stage, its exit status and the end of its log), when COLMAP changed a pose, or when no point at all
// could be triangulated.
ColmapModel TriangulateKnownPoses(const std::filesystem::path& image_dir, const std::vector<std::string>& image_names,
                                  const std::vector<Camera>& cameras, const std::filesystem::path& work_dir,
                                  const ColmapRunOptions& options, const SfmProgressCallback& progress = {});

// Summary figures of a model, for logs and docs.
struct SfmModelStats {
  int num_images = 0;
  int images_with_points = 0;  // images observing at least one 3D point
  int64_t num_points = 0;
  double mean_track_length = 0;
  double mean_reprojection_error = 0;  // px, COLMAP's per-point error averaged over points
  // Keypoints an image holds in the model, averaged over all images; COLMAP leaves an image that has
  // no verified match with any other without keypoints.
  double mean_keypoints_per_image = 0;
};
SfmModelStats ComputeSfmModelStats(const ColmapModel& model);

}  // namespace atlasgs
