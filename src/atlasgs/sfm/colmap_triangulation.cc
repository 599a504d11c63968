#include "atlasgs/sfm/colmap_triangulation.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "atlasgs/sfm/colmap_database.h"
#include "atlasgs/sfm/colmap_stages.h"
#include "atlasgs/sfm/process.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;

const char* ToString(SfmMatcher matcher) {
  return matcher == SfmMatcher::kSequential ? "sequential" : "exhaustive";
}

SfmMatcher ParseSfmMatcher(const std::string& name) {
  if (name == "exhaustive") return SfmMatcher::kExhaustive;
  if (name == "sequential") return SfmMatcher::kSequential;
  throw Error(StrCat("unknown matcher '", name, "' (expected exhaustive or sequential)"));
}

void ColmapRunOptions::Validate() const {
  ATLASGS_CHECK(!colmap.empty(), "sfm: colmap (the executable) must not be empty");
  ATLASGS_CHECK(num_threads == -1 || num_threads >= 1, "sfm: num_threads must be -1 (all cores) or >= 1, got ",
                num_threads);
  ATLASGS_CHECK(sequential_overlap >= 1, "sfm: sequential_overlap must be >= 1, got ", sequential_overlap);
  ATLASGS_CHECK(max_image_size >= 16, "sfm: max_image_size must be >= 16, got ", max_image_size);
  ATLASGS_CHECK(max_num_features >= 1, "sfm: max_num_features must be >= 1, got ", max_num_features);
}

namespace {

constexpr int kPinholeModelId = 1;  // COLMAP's CameraModelId of PINHOLE (fx, fy, cx, cy)

bool SameIntrinsics(const Intrinsics& a, const Intrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy && a.cx == b.cx && a.cy == b.cy;
}

std::vector<double> PinholeParams(const Intrinsics& k) { return {k.fx, k.fy, k.cx, k.cy}; }

void CheckInputs(const fs::path& image_dir, const std::vector<std::string>& names, const std::vector<Camera>& cameras) {
  ATLASGS_CHECK(names.size() == cameras.size(), "sfm: ", names.size(), " image names but ", cameras.size(), " cameras");
  ATLASGS_CHECK(names.size() >= 2, "sfm: triangulation needs at least 2 images, got ", names.size());
  std::set<std::string> seen;
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string& name = names[i];
    // COLMAP's image list is one name per line, trimmed.
    ATLASGS_CHECK(!name.empty() && name.find_first_of("\n\r") == std::string::npos && !std::isspace(static_cast<unsigned char>(name.front())) &&
                      !std::isspace(static_cast<unsigned char>(name.back())),
                  "sfm: image name '", name, "' cannot be listed for COLMAP (empty, line break or edge whitespace)");
    ATLASGS_CHECK(seen.insert(name).second, "sfm: image '", name, "' is listed twice");
    ATLASGS_CHECK(fs::is_regular_file(image_dir / name), (image_dir / name).string(), ": image not found");
    ATLASGS_CHECK(cameras[i].intrinsics.IsValid(), "sfm: image '", name, "' has invalid intrinsics");
  }
}

// The images' COLMAP ids, and checks that feature_extractor took every image with its camera.
std::vector<const ColmapDatabaseImage*> MatchDatabase(const ColmapDatabase& db, const fs::path& db_path,
                                                      const std::vector<std::string>& names,
                                                      const std::vector<Camera>& cameras) {
  std::vector<const ColmapDatabaseImage*> out;
  for (size_t i = 0; i < names.size(); ++i) {
    const ColmapDatabaseImage* image = db.FindImage(names[i]);
    ATLASGS_CHECK(image, db_path.string(), ": feature_extractor did not store image '", names[i],
                  "' (unreadable? see logs/feature_extractor*.log)");
    const auto cam = db.cameras.find(image->camera_id);
    ATLASGS_CHECK(cam != db.cameras.end(), db_path.string(), ": image '", names[i], "' has no camera row");
    const Intrinsics& k = cameras[i].intrinsics;
    ATLASGS_CHECK(cam->second.width == static_cast<uint64_t>(k.width) &&
                      cam->second.height == static_cast<uint64_t>(k.height),
                  "sfm: image '", names[i], "' is ", cam->second.width, "x", cam->second.height,
                  " pixels but its camera is ", k.width, "x", k.height);
    ATLASGS_CHECK(cam->second.model_id == kPinholeModelId && cam->second.params == PinholeParams(k), db_path.string(),
                  ": camera of image '", names[i], "' is not the PINHOLE camera that was asked for");
    out.push_back(image);
  }
  return out;
}

// Largest difference between two poses: rotation matrix entries and translation (metres).
double PoseDifference(const Rigid3& a, const Rigid3& b) {
  return std::max((a.rotation - b.rotation).cwiseAbs().maxCoeff(), (a.translation - b.translation).cwiseAbs().maxCoeff());
}

}  // namespace

ColmapModel TriangulateKnownPoses(const fs::path& image_dir, const std::vector<std::string>& image_names,
                                  const std::vector<Camera>& cameras, const fs::path& work_dir,
                                  const ColmapRunOptions& options, const SfmProgressCallback& progress) {
  options.Validate();
  CheckInputs(image_dir, image_names, cameras);
  const fs::path colmap = FindColmap(options.colmap);

  const fs::path input_dir = work_dir / "input_model";
  const fs::path output_dir = work_dir / "triangulated";
  CreateFolders(work_dir);
  const fs::path db_path = FreshDatabase(work_dir);
  fs::remove_all(input_dir);
  fs::remove_all(output_dir);
  CreateFolders(output_dir);
  ColmapStageRunner runner(colmap, work_dir / "logs", progress);
  const std::string threads = std::to_string(options.num_threads);

  // 1. Features, one feature_extractor run (and so one COLMAP camera) per distinct intrinsics.
  std::vector<int> group_of(image_names.size(), -1);
  std::vector<Intrinsics> groups;
  for (size_t i = 0; i < cameras.size(); ++i) {
    for (size_t g = 0; g < groups.size() && group_of[i] < 0; ++g)
      if (SameIntrinsics(groups[g], cameras[i].intrinsics)) group_of[i] = static_cast<int>(g);
    if (group_of[i] < 0) {
      group_of[i] = static_cast<int>(groups.size());
      groups.push_back(cameras[i].intrinsics);
    }
  }
  for (size_t g = 0; g < groups.size(); ++g) {
    const std::string suffix = groups.size() == 1 ? "" : "_" + std::to_string(g + 1);
    const fs::path list = work_dir / ("image_list" + suffix + ".txt");
    std::vector<std::string> group_names;
    for (size_t i = 0; i < image_names.size(); ++i)
      if (group_of[i] == static_cast<int>(g)) group_names.push_back(image_names[i]);
    WriteImageList(list, group_names);
    const Intrinsics& k = groups[g];
    std::vector<std::string> args = {
        "--database_path", db_path.string(), "--image_path", image_dir.string(), "--image_list_path", list.string(),
        "--ImageReader.camera_model", "PINHOLE", "--ImageReader.single_camera", "1", "--ImageReader.camera_params",
        StrCat(ColmapNumber(k.fx), ",", ColmapNumber(k.fy), ",", ColmapNumber(k.cx), ",", ColmapNumber(k.cy))};
    const std::vector<std::string> sift = SiftExtractionArgs(options);
    args.insert(args.end(), sift.begin(), sift.end());
    runner.Colmap("feature_extractor" + suffix, "feature_extractor", args);
  }

  // 2. Matching and geometric verification.
  runner.Match(db_path, options);

  // 3. The known model under COLMAP's ids, without points (binary: names may hold spaces).
  ColmapDatabase db;
  runner.Timed("input_model", [&] {
    db = ReadColmapDatabase(db_path);
    const auto db_images = MatchDatabase(db, db_path, image_names, cameras);
    ColmapModel input;
    for (size_t i = 0; i < image_names.size(); ++i) {
      const uint32_t camera_id = db_images[i]->camera_id;
      if (!input.cameras.count(camera_id)) {
        const Intrinsics& k = cameras[i].intrinsics;
        input.cameras[camera_id] = {camera_id, "PINHOLE", static_cast<uint64_t>(k.width),
                                    static_cast<uint64_t>(k.height), PinholeParams(k)};
      }
      ColmapImage image;
      image.image_id = db_images[i]->image_id;
      image.camera_id = camera_id;
      image.name = image_names[i];
      image.qvec = cameras[i].cam_from_world.QuaternionWxyz();
      image.tvec = cameras[i].cam_from_world.translation;
      input.images[image.image_id] = std::move(image);
    }
    WriteColmapModelBinary(input_dir, input);
  });

  // 4. Triangulation with everything but the points fixed. COLMAP 3.8's point_triangulator already
  // forces refine_focal_length / principal_point / extra_params / extrinsics off in its bundle
  // adjustment; the Mapper flags are passed as well so an older or newer COLMAP does the same.
  runner.Colmap("point_triangulator", "point_triangulator",
                {"--database_path", db_path.string(), "--image_path", image_dir.string(), "--input_path",
                 input_dir.string(), "--output_path", output_dir.string(), "--Mapper.ba_refine_focal_length", "0",
                 "--Mapper.ba_refine_principal_point", "0", "--Mapper.ba_refine_extra_params", "0",
                 "--Mapper.num_threads", threads});

  ColmapModel model = ReadColmapModel(output_dir);
  ATLASGS_CHECK(model.images.size() == image_names.size(), output_dir.string(), ": ", model.images.size(),
                " images, expected ", image_names.size());
  for (size_t i = 0; i < image_names.size(); ++i) {
    const auto it = model.images.find(db.FindImage(image_names[i])->image_id);
    ATLASGS_CHECK(it != model.images.end() && it->second.name == image_names[i], output_dir.string(),
                  ": image '", image_names[i], "' is missing");
    const double moved = PoseDifference(it->second.CamFromWorld(), cameras[i].cam_from_world);
    ATLASGS_CHECK(moved < 1e-9, output_dir.string(), ": COLMAP changed the pose of '", image_names[i], "' by ", moved,
                  " (poses must stay fixed)");
  }
  if (model.points3D.empty()) {
    int64_t keypoints = 0;
    for (const auto& image : db.images) keypoints += image.num_keypoints;
    throw Error(StrCat("sfm: COLMAP triangulated no point (", keypoints / static_cast<int64_t>(db.images.size()),
                       " SIFT features per image, ", db.num_verified_pairs, " of ", db.num_matched_pairs,
                       " matched image pairs verified); see ", (work_dir / "logs").string()));
  }
  return model;
}

SfmModelStats ComputeSfmModelStats(const ColmapModel& model) {
  SfmModelStats s;
  s.num_images = static_cast<int>(model.images.size());
  s.num_points = static_cast<int64_t>(model.points3D.size());
  int64_t keypoints = 0;
  for (const auto& [id, image] : model.images) {
    keypoints += static_cast<int64_t>(image.xys.size());
    if (std::any_of(image.point3D_ids.begin(), image.point3D_ids.end(), [](int64_t p) { return p >= 0; }))
      ++s.images_with_points;
  }
  int64_t observations = 0;
  double error = 0;
  for (const auto& [id, point] : model.points3D) {
    observations += static_cast<int64_t>(point.track.size());
    error += point.error;
  }
  if (s.num_points > 0) {
    s.mean_track_length = static_cast<double>(observations) / s.num_points;
    s.mean_reprojection_error = error / s.num_points;
  }
  if (s.num_images > 0) s.mean_keypoints_per_image = static_cast<double>(keypoints) / s.num_images;
  return s;
}

}  // namespace atlasgs
