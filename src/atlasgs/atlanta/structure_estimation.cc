#include "atlasgs/atlanta/structure_estimation.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "atlasgs/util/error.h"
#include "atlasgs/util/median.h"

namespace atlasgs {

void StructureEstimationOptions::Validate() const {
  ransac.Validate();
  ATLASGS_CHECK(min_floor_points >= 3, "min_floor_points must be >= 3");
  ATLASGS_CHECK(ceiling_inlier_band > 0, "ceiling_inlier_band must be > 0");
  ATLASGS_CHECK(min_cameras_below_ceiling >= 0 && min_cameras_below_ceiling <= 1,
                "min_cameras_below_ceiling must be in [0, 1]");
}

namespace {

// Bilinear sample of [H,W,4] probabilities at pixel coordinate (x, y) (COLMAP convention: pixel
// centres at +0.5). Returns false outside the image. (The reference samples at the keypoint with
// cv2.remap, i.e. integer-centre coordinates: half a pixel off; fixed here.)
bool SampleProbabilities(const Frame& frame, int w, int h, double x, double y, double out[4]) {
  const double u = x - 0.5, v = y - 0.5;
  if (u < -0.5 || v < -0.5 || u > w - 0.5 || v > h - 0.5) return false;
  const int x0 = std::clamp(static_cast<int>(std::floor(u)), 0, w - 1), y0 = std::clamp(static_cast<int>(std::floor(v)), 0, h - 1);
  const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
  const double fx = std::clamp(u - x0, 0.0, 1.0), fy = std::clamp(v - y0, 0.0, 1.0);
  const Eigen::Vector4f p00 = frame.SemanticProbAt(x0, y0), p01 = frame.SemanticProbAt(x1, y0),
                        p10 = frame.SemanticProbAt(x0, y1), p11 = frame.SemanticProbAt(x1, y1);
  for (int c = 0; c < 4; ++c)
    out[c] = (1 - fy) * ((1 - fx) * p00[c] + fx * p01[c]) + fy * ((1 - fx) * p10[c] + fx * p11[c]);
  return true;
}

}  // namespace

std::vector<int> LiftSemantics(const Dataset& ds) {
  const size_t n = ds.points.size();
  std::vector<int> classes(n, -1);
  // Sampled from the frames' 8-bit maps: decoding every frame's probabilities first held 4.9 MB per
  // 640x480 frame at once (4.9 GB for 1,000 frames).
#pragma omp parallel for schedule(dynamic, 256)
  for (size_t i = 0; i < n; ++i) {
    double votes[4] = {0, 0, 0, 0};
    bool any = false;
    auto vote = [&](size_t f) {
      const Frame& frame = ds.frames[f];
      if (!frame.HasSemantics()) return;
      const Camera& cam = frame.camera;
      const Eigen::Vector3d p = cam.Project(ds.points.xyz[i]);
      if (p.z() <= 0) return;
      double s[4];
      if (!SampleProbabilities(frame, cam.intrinsics.width, cam.intrinsics.height, p.x(), p.y(), s)) return;
      for (int c = 0; c < 4; ++c) votes[c] += s[c];
      any = true;
    };
    if (ds.points.HasTracks()) {
      for (uint32_t f : ds.points.tracks[i]) vote(f);
    } else {
      for (size_t f = 0; f < ds.frames.size(); ++f) vote(f);
    }
    if (any) classes[i] = static_cast<int>(std::max_element(votes, votes + 4) - votes);
  }
  return classes;
}

Eigen::Vector3d GravityFromCamerasAndWalls(const Dataset& ds, std::string* source) {
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const auto& f : ds.frames) up += -f.camera.cam_from_world.rotation.transpose().col(1);  // -y of OpenCV camera
  up.normalize();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  int64_t walls = 0;
  for (const auto& f : ds.frames) {
    if (!f.HasNormal() || !f.HasSemantics()) continue;
    const torch::Tensor wall = (f.SemanticProb().argmax(-1) == kWall) & (f.SemanticConf() > 0.5);
    const torch::Tensor n_cam = f.Normal().index({wall}).to(torch::kFloat64);  // [M,3]
    if (n_cam.size(0) == 0) continue;
    Eigen::Matrix3d r = f.camera.cam_from_world.rotation.transpose();  // world_from_cam
    const torch::Tensor rot = torch::from_blob(r.data(), {3, 3}, torch::kFloat64).t().clone();  // row-major r
    const torch::Tensor n_world = torch::matmul(n_cam, rot.t());
    const torch::Tensor s = torch::matmul(n_world.t(), n_world).contiguous();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) scatter(a, b) += s[a][b].item<double>();
    walls += n_cam.size(0);
  }
  if (walls >= 1000) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter);
    Eigen::Vector3d g = es.eigenvectors().col(0);
    if (g.dot(up) < 0) g = -g;
    // Accept the wall direction only if it roughly agrees with the cameras (walls could be mislabelled).
    if (g.dot(up) > std::cos(30.0 * M_PI / 180)) {
      *source = "wall normals + cameras";
      return g;
    }
  }
  *source = "cameras";
  return up;
}

namespace {

// Robust offset along n of a set of points on one horizontal plane: the mean of the offsets within
// `band` of their median (the reference takes a plain mean, which mislabelled points drag).
bool BandMeanOffset(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& n, double band,
                    double* offset, int64_t* inliers) {
  std::vector<double> h;
  for (const auto& p : points) h.push_back(n.dot(p));
  const double med = Median(h);
  double sum = 0;
  int64_t cnt = 0;
  for (double v : h)
    if (std::abs(v - med) < band) sum += v, ++cnt;
  *inliers = cnt;
  if (cnt == 0) return false;
  *offset = sum / cnt;
  return true;
}

}  // namespace

StructureEstimate EstimateStructure(const Dataset& ds, const std::vector<int>& classes,
                                    const StructureEstimationOptions& opt, const LabelledPoints* supplement) {
  opt.Validate();
  ATLASGS_CHECK(classes.size() == ds.points.size(), "point classes do not match the point cloud");
  StructureEstimate est;
  std::vector<Eigen::Vector3d> floor, ceiling;
  for (size_t i = 0; i < classes.size(); ++i) {
    switch (classes[i]) {
      case kFloor: floor.push_back(ds.points.xyz[i]); break;
      case kCeiling: ceiling.push_back(ds.points.xyz[i]); break;
      case kWall: ++est.wall_points; break;
      case kOther: ++est.other_points; break;
      default: ++est.unlabelled_points;
    }
  }
  est.floor_points = static_cast<int64_t>(floor.size());
  est.ceiling_points = static_cast<int64_t>(ceiling.size());
  const Eigen::Vector3d center = ds.CameraCentroid();

  Eigen::Vector3d n;
  double d_f = 0;
  PlaneFit fit;
  if (est.floor_points >= opt.min_floor_points) fit = FitPlaneRansac(floor, opt.ransac);
  const bool sfm_floor = fit.ok && fit.inliers >= opt.min_floor_points;
  if (supplement) {
    // The floor-labelled points of the supplement, when the SfM cloud's fit no plane (too few SfM
    // floor points), or when their plane holds only a minority of them and the supplement's a
    // larger fraction (COLMAP on a plain road: 12 % of the floor points on the plane, the rest
    // metres off). A majority-supported SfM plane is kept: its points are more precise than the
    // priors' (clean room: 0.01 deg gravity error from the SfM floor, 0.2 deg from the priors').
    std::vector<Eigen::Vector3d> more;
    for (size_t i = 0; i < supplement->xyz.size(); ++i)
      if (supplement->classes[i] == kFloor) more.push_back(supplement->xyz[i]);
    PlaneFit prior_fit;
    if (static_cast<int64_t>(more.size()) >= opt.min_floor_points) prior_fit = FitPlaneRansac(more, opt.ransac);
    const bool prior_floor = prior_fit.ok && prior_fit.inliers >= opt.min_floor_points;
    auto fraction = [](const PlaneFit& f, size_t n) { return n > 0 ? static_cast<double>(f.inliers) / n : 0.0; };
    auto percent = [](double f) { return StrCat(std::round(1000 * f) / 10, " %"); };
    const double sfm_fraction = fit.ok ? fraction(fit, floor.size()) : 0.0;
    const double prior_fraction = prior_floor ? fraction(prior_fit, more.size()) : 0.0;
    if (prior_floor && (!sfm_floor || (sfm_fraction < 0.5 && prior_fraction > sfm_fraction))) {
      est.warnings.push_back(StrCat("only ", fit.ok ? fit.inliers : 0, " of ", est.floor_points,
                                    " floor-labelled SfM points fit a plane (", percent(sfm_fraction),
                                    "): floor from ", prior_fit.inliers, " of ", more.size(),
                                    " floor-labelled points of the depth priors (", percent(prior_fraction), ")"));
      fit = prior_fit;
      est.floor_points = static_cast<int64_t>(more.size());
      est.floor_source = "depth priors";
    }
  }
  if (fit.ok && fit.inliers >= opt.min_floor_points) {
    n = fit.normal;
    d_f = -fit.offset;  // n . x = d_f on the floor
    est.floor_inliers = fit.inliers;
    est.gravity_source = est.floor_source == "depth priors" ? "floor RANSAC on the depth priors" : "floor RANSAC";
    if (est.floor_source.empty()) est.floor_source = "SfM points";
    est.floor_measured = true;
  } else {
    n = GravityFromCamerasAndWalls(ds, &est.gravity_source);
    est.warnings.push_back(StrCat("only ", est.floor_points, " floor-labelled points: gravity from ",
                                  est.gravity_source));
    // Floor offset: a low percentile of all points along n (the floor is the lowest large surface).
    std::vector<double> h;
    for (const auto& p : ds.points.xyz) h.push_back(n.dot(p));
    if (!floor.empty()) {
      h.clear();
      for (const auto& p : floor) h.push_back(n.dot(p));
      d_f = Median(h);
    } else if (!h.empty()) {
      std::sort(h.begin(), h.end());
      d_f = h[static_cast<size_t>(0.02 * (h.size() - 1))];
      est.warnings.push_back("no floor points: floor offset from the 2nd percentile of all points along gravity");
    }
  }
  // Sign rule: gravity normal points from the floor up to the cameras.
  if (n.dot(center) < d_f) {
    n = -n;
    d_f = -d_f;
  }
  est.structure.gravity_normal = n;
  est.structure.floor_offset = d_f;

  // Ceiling: the band mean around the median of n . x over the ceiling points: the SfM cloud's, or
  // the supplement's when the cloud has too few.
  est.structure.has_ceiling = false;
  est.structure.ceiling_offset = 0;
  std::string source = "SfM points";
  if (est.ceiling_points < opt.min_ceiling_points && supplement) {
    std::vector<Eigen::Vector3d> more;
    for (size_t i = 0; i < supplement->xyz.size(); ++i)
      if (supplement->classes[i] == kCeiling) more.push_back(supplement->xyz[i]);
    if (static_cast<int64_t>(more.size()) >= opt.min_ceiling_points) {
      est.warnings.push_back(StrCat("only ", est.ceiling_points, " ceiling-labelled SfM points: ceiling from ",
                                    more.size(), " ceiling-labelled points of the depth priors"));
      ceiling = std::move(more);
      est.ceiling_points = static_cast<int64_t>(ceiling.size());
      source = "depth priors";
    }
  }
  if (est.ceiling_points >= opt.min_ceiling_points) {
    double offset = 0;
    const bool found = BandMeanOffset(ceiling, n, opt.ceiling_inlier_band, &offset, &est.ceiling_inliers);
    int64_t below = 0;
    for (const Frame& f : ds.frames) below += n.dot(f.camera.Center()) < offset;
    if (!found || offset <= d_f) {
      est.warnings.push_back("ceiling points lie below the floor: ceiling ignored");
    } else if (below < opt.min_cameras_below_ceiling * static_cast<double>(ds.frames.size())) {
      est.warnings.push_back(StrCat("the ceiling-labelled ", source, " lie ", offset - d_f, " m above the floor, below ",
                                    ds.frames.size() - below, " of ", ds.frames.size(),
                                    " cameras: not a ceiling; no ceiling (outdoor mode)"));
    } else {
      est.structure.ceiling_offset = offset;
      est.structure.has_ceiling = true;
      est.ceiling_source = source;
    }
  } else {
    est.warnings.push_back(StrCat("only ", est.ceiling_points, " ceiling-labelled points: no ceiling (outdoor mode)"));
  }
  return est;
}

}  // namespace atlasgs
