#include "atlasgs/sfm/colmap_reconstruction.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "atlasgs/sfm/colmap_stages.h"
#include "atlasgs/sfm/process.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/strings.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;

void SfmSceneOptions::Validate() const {
  colmap.Validate();
  static const std::set<std::string> kModels = {"PINHOLE", "SIMPLE_RADIAL", "OPENCV"};
  ATLASGS_CHECK(kModels.count(camera_model), "sfm: unknown camera model '", camera_model,
                "' (expected PINHOLE, SIMPLE_RADIAL or OPENCV)");
  ATLASGS_CHECK(abs_pose_max_error > 0 && std::isfinite(abs_pose_max_error), "sfm: abs_pose_max_error must be > 0 px, got ",
                abs_pose_max_error);
  ATLASGS_CHECK(filter_max_reproj_error > 0 && std::isfinite(filter_max_reproj_error),
                "sfm: filter_max_reproj_error must be > 0 px, got ", filter_max_reproj_error);
  ATLASGS_CHECK(init_min_num_inliers >= 15, "sfm: init_min_num_inliers must be >= 15 (COLMAP's verified-pair minimum), got ",
                init_min_num_inliers);
  ATLASGS_CHECK(poses.empty() || fs::is_directory(poses), poses.string(),
                ": --poses must be a COLMAP model folder (cameras and images .bin or .txt)");
}

std::vector<std::string> ListPhotos(const fs::path& dir) {
  ATLASGS_CHECK(fs::is_directory(dir), dir.string(), ": photo folder not found");
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

namespace {

constexpr double kColmapPeakThreshold = 0.02 / 3;  // COLMAP 3.8's SiftExtraction.peak_threshold default

// Cameras of `names` from a COLMAP model of the same photos (matched by file name).
std::vector<Camera> CamerasFromPoses(const fs::path& poses, const std::vector<std::string>& names) {
  const ColmapModel model = ReadColmapModel(poses);
  std::map<std::string, const ColmapImage*> by_name;
  for (const auto& [id, image] : model.images) by_name[fs::path(image.name).filename().string()] = &image;
  std::vector<Camera> cameras;
  std::vector<std::string> missing;
  for (const auto& name : names) {
    const auto it = by_name.find(name);
    if (it == by_name.end()) {
      missing.push_back(name);
      continue;
    }
    const auto cam = model.cameras.find(it->second->camera_id);
    ATLASGS_CHECK(cam != model.cameras.end(), poses.string(), ": image '", name, "' has no camera ",
                  it->second->camera_id);
    cameras.push_back({ColmapCameraToIntrinsics(cam->second, poses.string()), it->second->CamFromWorld()});
  }
  if (!missing.empty()) {
    throw Error(StrCat(poses.string(), ": ", missing.size(), " of the ", names.size(), " photos have no pose (",
                       JoinFirst(missing, 5), ")"));
  }
  return cameras;
}

// The mapper's models (<sparse>/0, 1, ...), the one with the most images first.
std::vector<std::pair<fs::path, ColmapModel>> MapperModels(const fs::path& sparse) {
  std::vector<std::pair<fs::path, ColmapModel>> models;
  if (fs::is_directory(sparse))
    for (const auto& entry : fs::directory_iterator(sparse))
      if (entry.is_directory() && fs::exists(entry.path() / "images.bin"))
        models.emplace_back(entry.path(), ReadColmapModel(entry.path()));
  std::sort(models.begin(), models.end(), [](const auto& a, const auto& b) {
    return a.second.images.size() != b.second.images.size() ? a.second.images.size() > b.second.images.size()
                                                            : a.first < b.first;
  });
  return models;
}

}  // namespace

SfmSceneResult BuildSceneFromPhotos(const fs::path& photo_dir, const fs::path& scene_dir, const SfmSceneOptions& options,
                                    const SfmProgressCallback& progress) {
  options.Validate();
  const std::vector<std::string> names = ListPhotos(photo_dir);
  ATLASGS_CHECK(names.size() >= 3, photo_dir.string(), ": ", names.size(),
                " photos (.png, .jpg, .jpeg); SfM needs at least 3, better dozens with overlap");
  for (const char* part : {"images", "sparse"})
    ATLASGS_CHECK(!fs::exists(scene_dir / part), (scene_dir / part).string(),
                  ": the scene folder already holds a scene; remove it or choose another folder");
  const fs::path colmap = FindColmap(options.colmap.colmap);
  const fs::path work = scene_dir / "colmap";
  const fs::path model_dir = scene_dir / "sparse" / "0";
  CreateFolders(work);
  SfmSceneResult result;
  result.num_photos = int(names.size());
  result.model_dir = model_dir;

  if (!options.poses.empty()) {
    // Known poses: the photos are the scene's images as they are (PINHOLE), the points triangulated.
    const std::vector<Camera> cameras = CamerasFromPoses(options.poses, names);
    CreateFolders(scene_dir / "images");
    for (const auto& name : names) fs::copy_file(photo_dir / name, scene_dir / "images" / name);
    result.model = TriangulateKnownPoses(scene_dir / "images", names, cameras, work, options.colmap, progress);
    result.num_models = 1;
  } else {
    ColmapStageRunner runner(colmap, work / "logs", progress);
    const std::string threads = std::to_string(options.colmap.num_threads);
    const fs::path db = FreshDatabase(work);
    fs::remove_all(work / "sparse");
    fs::remove_all(work / "undistorted");
    CreateFolders(work / "sparse");
    WriteImageList(work / "image_list.txt", names);
    std::vector<std::string> extract_args = {
        "--database_path", db.string(), "--image_path", photo_dir.string(), "--image_list_path",
        (work / "image_list.txt").string(), "--ImageReader.camera_model", options.camera_model,
        "--ImageReader.single_camera", options.per_image_cameras ? "0" : "1"};
    const std::vector<std::string> sift = SiftExtractionArgs(options.colmap);
    extract_args.insert(extract_args.end(), sift.begin(), sift.end());
    if (options.low_texture)
      extract_args.insert(extract_args.end(), {"--SiftExtraction.peak_threshold", ColmapNumber(kColmapPeakThreshold / 3),
                                               "--SiftExtraction.domain_size_pooling", "1"});
    runner.Colmap("feature_extractor", "feature_extractor", extract_args);
    runner.Match(db, options.colmap);
    // COLMAP's mapper exits with status 1 when it cannot start a model (no initial pair): that is
    // said below in words; any other failure (a signal) is reported as it is.
    const ProcessResult mapped = runner.Run("mapper", "mapper",
                                            {"--database_path", db.string(), "--image_path", photo_dir.string(),
                                             "--output_path", (work / "sparse").string(), "--Mapper.num_threads",
                                             threads, "--Mapper.abs_pose_max_error", ColmapNumber(options.abs_pose_max_error),
                                             "--Mapper.filter_max_reproj_error",
                                             ColmapNumber(options.filter_max_reproj_error), "--Mapper.init_min_num_inliers",
                                             std::to_string(options.init_min_num_inliers)});
    if (!mapped.Succeeded() && mapped.term_signal != 0) throw Error(runner.FailureMessage("mapper", "mapper", mapped));
    const auto models = MapperModels(work / "sparse");
    result.num_models = int(models.size());
    if (models.empty() || models.front().second.images.size() < 2) {
      std::string message = StrCat("sfm: COLMAP's mapper registered ", models.empty() ? 0 : models.front().second.images.size(),
                                   " of ", names.size(), " photos (too few matches between them, or no initial ",
                                   "pair with enough parallax); log ", runner.LogOf("mapper").string(), ", last lines:");
      for (const auto& line : LastLines(runner.LogOf("mapper"), 15)) message += "\n  " + line;
      throw Error(message);
    }
    // Undistorted to PINHOLE; only the registered photos are written.
    runner.Colmap("image_undistorter", "image_undistorter",
                  {"--image_path", photo_dir.string(), "--input_path", models.front().first.string(), "--output_path",
                   (work / "undistorted").string(), "--output_type", "COLMAP"});
    result.model = ReadColmapModel(work / "undistorted" / "sparse");
    fs::rename(work / "undistorted" / "images", scene_dir / "images");
  }

  std::set<std::string> registered;
  for (const auto& [id, image] : result.model.images) registered.insert(image.name);
  for (const auto& name : names)
    if (!registered.count(name)) result.unregistered.push_back(name);
  result.registered = int(registered.size());
  result.stats = ComputeSfmModelStats(result.model);
  WriteColmapModelBinary(model_dir, result.model);
  WriteColmapModelText(model_dir, result.model);
  return result;
}

}  // namespace atlasgs

namespace atlasgs {
namespace {

double MedianOf(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
double MaxOf(const std::vector<double>& v) { return v.empty() ? 0 : *std::max_element(v.begin(), v.end()); }

}  // namespace

double PoseComparison::MedianCentreError() const { return MedianOf(centre_errors); }
double PoseComparison::MaxCentreError() const { return MaxOf(centre_errors); }
double PoseComparison::MedianRotationError() const { return MedianOf(rotation_errors); }
double PoseComparison::MaxRotationError() const { return MaxOf(rotation_errors); }

PoseComparison ComparePoses(const ColmapModel& estimate, const ColmapModel& reference) {
  std::map<std::string, Rigid3> ref;
  for (const auto& [id, image] : reference.images) ref[fs::path(image.name).filename().string()] = image.CamFromWorld();
  PoseComparison c;
  std::vector<Rigid3> est_poses, ref_poses;
  for (const auto& [id, image] : estimate.images) {
    const auto it = ref.find(fs::path(image.name).filename().string());
    if (it == ref.end()) continue;
    c.names.push_back(it->first);
    est_poses.push_back(image.CamFromWorld());
    ref_poses.push_back(it->second);
  }
  c.matched = int(c.names.size());
  ATLASGS_CHECK(c.matched >= 3, "sfm: only ", c.matched, " images are in both models; the comparison needs 3");
  std::vector<Eigen::Vector3d> est(c.matched), gt(c.matched);
  for (int i = 0; i < c.matched; ++i) {
    est[i] = est_poses[i].Inverse().translation;
    gt[i] = ref_poses[i].Inverse().translation;
  }
  // reference ~ s M estimate + t, fitted on the images in `use`. M from the cameras' orientations:
  // each camera gives R_ref^T R_est, and M is their chordal mean (the rotation nearest their sum).
  // Centres alone fix R poorly when the cameras lie near a plane, as a walk around a room does. s
  // and t then fit the centres in the least-squares sense.
  struct Similarity {
    double scale = 1;
    Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
    Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  };
  auto fit = [&](const std::vector<char>& use) {
    Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
    Eigen::Vector3d est_mean = Eigen::Vector3d::Zero(), gt_mean = Eigen::Vector3d::Zero();
    int n = 0;
    for (int i = 0; i < c.matched; ++i) {
      if (!use[i]) continue;
      sum += ref_poses[i].rotation.transpose() * est_poses[i].rotation;
      est_mean += est[i], gt_mean += gt[i], ++n;
    }
    est_mean /= n, gt_mean /= n;
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d fix = Eigen::Matrix3d::Identity();
    fix(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
    // With X_ref = s M X_est + t a camera's rotation maps as R_ref = R_est M^T, i.e. M = R_ref^T R_est.
    Similarity sim;
    sim.rot = svd.matrixU() * fix * svd.matrixV().transpose();
    double num = 0, den = 0;
    for (int i = 0; i < c.matched; ++i) {
      if (!use[i]) continue;
      num += (sim.rot * (est[i] - est_mean)).dot(gt[i] - gt_mean);
      den += (est[i] - est_mean).squaredNorm();
    }
    ATLASGS_CHECK(den > 0 && num > 0,
                  "sfm: the matched cameras of the estimate do not spread (or the frames are mirrored)");
    sim.scale = num / den;
    sim.shift = gt_mean - sim.scale * sim.rot * est_mean;
    return sim;
  };
  auto errors = [&](const Similarity& sim) {
    c.scale = sim.scale;
    c.centre_errors.clear();
    c.rotation_errors.clear();
    for (int i = 0; i < c.matched; ++i) {
      c.centre_errors.push_back((sim.scale * sim.rot * est[i] + sim.shift - gt[i]).norm());
      // A reference-world point X is X_est = rot^T (X - t) / s in the estimate's frame, so the
      // estimate's camera rotation in the reference frame is R_est rot^T.
      const Eigen::Matrix3d d = ref_poses[i].rotation.transpose() * est_poses[i].rotation * sim.rot.transpose();
      c.rotation_errors.push_back(Eigen::AngleAxisd(d).angle() * 180 / M_PI);
    }
  };
  // A few misplaced cameras would drag a least-squares fit and spread their error over all the
  // others: fit again on the cameras within 3x the median centre error (and 3x the median
  // rotation error) of the previous fit, until the set stops changing (at most 5 rounds, and
  // never on fewer than half the cameras).
  double spread = 0;
  for (int i = 0; i < c.matched; ++i) spread = std::max(spread, (gt[i] - gt[0]).norm());
  std::vector<char> use(c.matched, 1);
  errors(fit(use));
  for (int round = 0; round < 5; ++round) {
    const double centre_bound = std::max(3 * MedianOf(c.centre_errors), 1e-9 * spread);
    const double rotation_bound = std::max(3 * MedianOf(c.rotation_errors), 1e-6);
    std::vector<char> next(c.matched);
    for (int i = 0; i < c.matched; ++i)
      next[i] = c.centre_errors[i] <= centre_bound && c.rotation_errors[i] <= rotation_bound;
    if (std::count(next.begin(), next.end(), 1) < std::max(3, c.matched / 2) || next == use) break;
    use = next;
    errors(fit(use));
  }
  c.fitted = int(std::count(use.begin(), use.end(), 1));
  return c;
}

}  // namespace atlasgs
