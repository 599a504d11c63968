// A scene from a user's photos by COLMAP (Debian's colmap 3.8, CPU only), in the AtlasGS layout:
//   without poses: feature_extractor (the chosen camera model; one camera for all photos unless
//     per_image_cameras), matching, mapper (incremental SfM; when it makes several models the one
//     with the most images is kept), image_undistorter (to PINHOLE, as atlasgs and the reference
//     need);
//   with poses (a COLMAP model of the same photos with PINHOLE cameras): the SfM points are
//     triangulated at those poses (TriangulateKnownPoses), as the reference's process_colmap.py does.
// Writes <scene>/images/ (the undistorted photos), <scene>/sparse/0/ (binary and text model) and
// <scene>/colmap/ (database.db, COLMAP's own models, one log per stage in logs/).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/sfm/colmap_triangulation.h"

namespace atlasgs {

struct SfmSceneOptions {
  ColmapRunOptions colmap;
  // COLMAP's camera model for the photos: PINHOLE, SIMPLE_RADIAL (COLMAP's default, for most
  // phones and cameras) or OPENCV (wide lenses). Ignored with `poses`.
  std::string camera_model = "SIMPLE_RADIAL";
  bool per_image_cameras = false;  // one camera per photo (photos from several cameras or zooms)
  // Plain surfaces: SIFT with a third of COLMAP's peak threshold (0.0067 / 3) and domain-size
  // pooling, for more features on weak texture. Registers more photos of plain rooms, at the risk
  // of a misplaced one (docs/sfm.md has the figures); off by default.
  bool low_texture = false;
  // The mapper's acceptance thresholds, stricter than COLMAP 3.8's (12 px, 4 px, 100). Measured on
  // 80-view rooms, clean and realistic, with and without low_texture (docs/sfm.md): COLMAP's
  // thresholds let views with ambiguous matches on repetitive texture register 0.4-1.3 m off and
  // keep observations that double the median centre error; these register as many views on three
  // of four databases (one fewer on the fourth; a second matching of it, COLMAP's matching not being
  // deterministic, 16 views instead of 28) with half the median error and no view off by more than
  // 0.5 m. A larger first pair matters too: COLMAP halves init_min_num_inliers until it finds a
  // pair, so a sparse capture still starts.
  double abs_pose_max_error = 4;       // px: a view registers with 2D-3D inliers within this
  double filter_max_reproj_error = 2;  // px: observations beyond this are dropped after each BA
  int init_min_num_inliers = 200;      // verified matches of the first pair, at least
  // A COLMAP model folder (cameras + images) holding every photo by name with a PINHOLE or
  // SIMPLE_PINHOLE camera: triangulate at these poses instead of estimating them.
  std::filesystem::path poses;
  void Validate() const;  // throws atlasgs::Error naming the bad option
};

struct SfmSceneResult {
  int num_photos = 0;
  int registered = 0;                     // photos in the scene's model
  std::vector<std::string> unregistered;  // photos COLMAP could not place (left out of the scene)
  int num_models = 0;                     // models the mapper made (1 with poses)
  SfmModelStats stats;
  ColmapModel model;                      // the scene's sparse/0
  std::filesystem::path model_dir;        // <scene>/sparse/0
};

// Image files directly in `dir` (.png, .jpg, .jpeg in any case), sorted by name.
std::vector<std::string> ListPhotos(const std::filesystem::path& dir);

// Throws atlasgs::Error naming the photo folder, the scene or the COLMAP stage when something fails:
// fewer than 3 photos, a scene folder that already holds images/ or sparse/, a photo missing from
// `poses`, a mapper that registered fewer than 2 photos (too few matches or no initial pair; the
// error carries the end of the mapper's log).
SfmSceneResult BuildSceneFromPhotos(const std::filesystem::path& photo_dir, const std::filesystem::path& scene_dir,
                                    const SfmSceneOptions& options, const SfmProgressCallback& progress = {});

}  // namespace atlasgs

namespace atlasgs {

// How well the poses of `estimate` match those of `reference` (images matched by file name) after
// the similarity transform that maps the estimate's frame onto the reference's: its rotation is the
// chordal mean of the cameras' relative orientations, its scale and translation the least-squares
// fit of the camera centres given that rotation. These are the errors of a reconstruction whose
// frame is arbitrary. (Centres alone fix the rotation poorly for cameras near a plane.) The fit is
// robust: it is repeated on the cameras within 3x the median centre and rotation errors of the
// previous fit (at most 5 rounds, never on fewer than half of them), so that a few misplaced
// cameras show their own error instead of spreading it over the others.
struct PoseComparison {
  int matched = 0;                      // images in both models
  int fitted = 0;                       // of those, the ones the final similarity was fitted on
  double scale = 1;                     // reference units per estimate unit
  std::vector<std::string> names;       // matched images
  std::vector<double> centre_errors;    // per matched image, reference units, after alignment
  std::vector<double> rotation_errors;  // per matched image, degrees, after alignment
  double MedianCentreError() const;
  double MaxCentreError() const;
  double MedianRotationError() const;
  double MaxRotationError() const;
};
// Throws when fewer than 3 images match.
PoseComparison ComparePoses(const ColmapModel& estimate, const ColmapModel& reference);

}  // namespace atlasgs
