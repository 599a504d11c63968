#include "atlasgs/train/depth_anchoring.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include <ATen/Parallel.h>

#include "atlasgs/util/interrupt.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/median.h"

namespace atlasgs {
namespace {

// Row-major float view of an [H,W] tensor (contiguous float32).
struct DepthMap {
  const float* data = nullptr;
  int width = 0, height = 0;
  float At(int x, int y) const { return data[static_cast<int64_t>(y) * width + x]; }
};

DepthMap View(const torch::Tensor& t) {
  return {t.data_ptr<float>(), static_cast<int>(t.size(1)), static_cast<int>(t.size(0))};
}

// Calls f(X, x, y) for the world point X of every `stride`-th pixel (x, y) (pixel centres, starting
// at stride/2) where the metric target is positive.
template <typename F>
void ForEachBackProjected(const Camera& camera, const DepthMap& target, int stride, F&& f) {
  const Eigen::Vector3d centre = camera.Center();
  for (int y = stride / 2; y < target.height; y += stride)
    for (int x = stride / 2; x < target.width; x += stride) {
      const float z = target.At(x, y);
      if (!(z > 0)) continue;
      f(Eigen::Vector3d(centre + z * camera.RayDirectionInWorld(x + 0.5, y + 0.5)), x, y);
    }
}

// Pixel of a projection inside the image, or false.
bool PixelOf(const Eigen::Vector3d& p, int width, int height, int* x, int* y) {
  if (!(p.z() > 0)) return false;
  *x = static_cast<int>(std::floor(p.x()));
  *y = static_cast<int>(std::floor(p.y()));
  return *x >= 0 && *y >= 0 && *x < width && *y < height;
}

// A frame's current metric depth for prior value `prior` at pixel (x, y).
double CurrentDepth(const FrameDepthAnchor& a, double x, double y, double prior) {
  return a.map.empty() ? a.fit.scale * prior + a.fit.shift : a.map.Apply(x, y, prior);
}

// The pool's back-projected targets as seen by an unanchored frame: each point's cell, depth in the
// frame and the frame's prior at its pixel, and the front-most depth per cell (the z-buffer).
struct ProjectedPool {
  struct Point {
    int cell;
    float x, y, z, prior;  // pixel of the projection, its depth, the frame's prior there
  };
  std::vector<Point> points;
  std::vector<float> zmin;  // per cell
  int valid_cells = 0;      // cells whose centre pixel has a valid prior
};

// A frame's back-projected targets (ForEachBackProjected's points, in its order), cut into runs of
// consecutive points with a bounding sphere each, so that a run wholly outside another frame's
// frustum is skipped without projecting its points. The cull is exact: a skipped point would have
// failed PixelOf. Without it the consensus projected every frame's targets into every other frame,
// O(frames^2) projections, many of them outside (the cull keeps the order, so the sums are as before).
struct BackProjectedTargets {
  static constexpr int kRun = 32;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector4d> spheres;  // per run of kRun points: centre, radius
};

BackProjectedTargets BackProject(const Frame& frame, const FrameDepthAnchor& anchor, int cell) {
  BackProjectedTargets b;
  const torch::Tensor target = anchor.Target(frame);
  ForEachBackProjected(frame.camera, View(target), cell,
                       [&](const Eigen::Vector3d& X, int, int) { b.points.push_back(X); });
  for (size_t i = 0; i < b.points.size(); i += BackProjectedTargets::kRun) {
    const size_t end = std::min(b.points.size(), i + BackProjectedTargets::kRun);
    Eigen::Vector3d lo = b.points[i], hi = b.points[i];
    for (size_t j = i; j < end; ++j) {
      lo = lo.cwiseMin(b.points[j]);
      hi = hi.cwiseMax(b.points[j]);
    }
    const Eigen::Vector3d c = 0.5 * (lo + hi);
    double r = 0;
    for (size_t j = i; j < end; ++j) r = std::max(r, (b.points[j] - c).norm());
    b.spheres.emplace_back(c.x(), c.y(), c.z(), r * (1 + 1e-9) + 1e-12);
  }
  return b;
}

// Back-projects the targets of `views` into (*out)[view] (sized to the dataset's frames on first
// use; frames without a target stay empty), leaving the other frames' entries as they are.
void BackProjectTargets(const Dataset& ds, const std::vector<int>& views, const std::vector<FrameDepthAnchor>& anchors,
                        int cell, std::vector<BackProjectedTargets>* out) {
  out->resize(ds.frames.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (size_t i = 0; i < views.size(); ++i) {
    const int g = views[i];
    if (InterruptRequested()) continue;
    if (anchors[g].anchored()) (*out)[g] = BackProject(ds.frames[g], anchors[g], cell);
  }
  ThrowIfInterrupted("the depth anchoring");
}

// The frames of `candidates` (other than `view`) whose targets `view` is fitted against: all of them
// when they are at most max_frames (ProjectPool culls what is out of view), else the max_frames with
// the most runs of back-projected targets in its frustum (ties to the earlier candidate; frames with
// none add no point); in the candidates' order, so that the sums run as without a limit.
std::vector<int> PoolFor(const Dataset& ds, int view, const std::vector<int>& candidates,
                         const std::vector<BackProjectedTargets>& back_projected, int max_frames) {
  std::vector<int> others;
  for (int g : candidates)
    if (g != view) others.push_back(g);
  if (static_cast<int>(others.size()) <= max_frames) return others;  // no ranking: no sphere test twice
  const Camera& camera = ds.frames[view].camera;
  const ViewFrustum frustum(camera, camera.intrinsics.width, camera.intrinsics.height);
  std::vector<std::pair<int, int>> in_view;  // (-runs in view, position in candidates)
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i] == view) continue;
    int runs = 0;
    for (const Eigen::Vector4d& s : back_projected[candidates[i]].spheres)
      runs += !frustum.SphereOutside(s.head<3>(), s[3]);
    if (runs > 0) in_view.emplace_back(-runs, static_cast<int>(i));
  }
  if (static_cast<int>(in_view.size()) > max_frames) {
    std::partial_sort(in_view.begin(), in_view.begin() + max_frames, in_view.end());
    in_view.resize(max_frames);
    std::sort(in_view.begin(), in_view.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  }
  std::vector<int> pool;
  for (const auto& [runs, i] : in_view) pool.push_back(candidates[i]);
  return pool;
}

ProjectedPool ProjectPool(const Dataset& ds, int view, const std::vector<int>& pool,
                          const std::vector<BackProjectedTargets>& back_projected, int cell) {
  const Frame& f = ds.frames[view];
  const torch::Tensor prior_t = f.Depth().contiguous();
  const DepthMap prior = View(prior_t);
  const int cw = (prior.width + cell - 1) / cell, ch = (prior.height + cell - 1) / cell;
  ProjectedPool out;
  for (int y = cell / 2; y < prior.height; y += cell)
    for (int x = cell / 2; x < prior.width; x += cell) out.valid_cells += prior.At(x, y) > 0;
  out.zmin.assign(static_cast<size_t>(cw) * ch, std::numeric_limits<float>::infinity());
  const ViewFrustum frustum(f.camera, prior.width, prior.height);
  for (int g : pool) {
    const BackProjectedTargets& b = back_projected[g];
    for (size_t run = 0; run < b.spheres.size(); ++run) {
      const Eigen::Vector4d& s = b.spheres[run];
      if (frustum.SphereOutside(s.head<3>(), s[3])) continue;
      const size_t end = std::min(b.points.size(), (run + 1) * BackProjectedTargets::kRun);
      for (size_t i = run * BackProjectedTargets::kRun; i < end; ++i) {
        const Eigen::Vector3d p = f.camera.Project(b.points[i]);
        int x, y;
        if (!PixelOf(p, prior.width, prior.height, &x, &y)) continue;
        const int c = (y / cell) * cw + x / cell;
        const float z = static_cast<float>(p.z());
        out.zmin[c] = std::min(out.zmin[c], z);
        const float d = prior.At(x, y);
        if (d > 0) out.points.push_back({c, static_cast<float>(p.x()), static_cast<float>(p.y()), z, d});
      }
    }
  }
  return out;
}

// One sample per cell (mean prior, z and pixel) over the points `keep` accepts.
template <typename Keep>
std::vector<DepthSample> CellSamples(const ProjectedPool& pool, Keep&& keep) {
  std::vector<DepthSample> sum(pool.zmin.size(), DepthSample{0, 0, 0, 0});
  std::vector<int> count(pool.zmin.size(), 0);
  for (const auto& p : pool.points)
    if (keep(p)) {
      DepthSample& c = sum[p.cell];
      c.prior += p.prior;
      c.z += p.z;
      c.x += p.x;
      c.y += p.y;
      ++count[p.cell];
    }
  std::vector<DepthSample> samples;
  for (size_t c = 0; c < count.size(); ++c)
    if (count[c] > 0) {
      const double n = count[c];
      samples.push_back({sum[c].prior / n, sum[c].z / n, sum[c].x / n, sum[c].y / n});
    }
  return samples;
}

// A frame's own samples: its SfM points', then the extra ones (AnchorDepthPriors).
std::vector<DepthSample> OwnSamples(const Dataset& ds, int v, const std::vector<std::vector<DepthSample>>* extra) {
  std::vector<DepthSample> own = SfmDepthSamples(ds.frames[v], v, ds.points, nullptr);
  if (extra) own.insert(own.end(), (*extra)[v].begin(), (*extra)[v].end());
  return own;
}

// The robust affine fit to `samples` and the frame's own SfM samples; not ok below `need` of them.
DepthAlignment FitWithOwn(std::vector<DepthSample> samples, const std::vector<DepthSample>& own, int need,
                          const AffineRidge& ridge) {
  samples.insert(samples.end(), own.begin(), own.end());
  DepthAlignment a = static_cast<int>(samples.size()) >= need ? FitDepthSamples(samples, need, ridge) : DepthAlignment{};
  a.points = static_cast<int>(samples.size());
  return a;
}

// The propagated fit of an unanchored frame. The first fit takes, per cell, the points within `tol`
// of the front-most one (what lies behind is occluded there). That window is one-sided: the pool's
// targets scatter by a few per cent around the surface, the nearest of them is early, and the window
// cuts off the far half of the scatter, so the first fit is biased towards the camera (the plain
// walls of the realistic room's propagated frames: median target / GT depth 0.975). The fit is then
// refined with the points within `tol` of the fitted depth, a window centred on the surface, until
// it settles (0.985 there).
DepthAlignment PropagatedFit(const ProjectedPool& pool, const std::vector<DepthSample>& own, double tol, int need,
                             const AffineRidge& ridge) {
  DepthAlignment a = FitWithOwn(
      CellSamples(pool, [&](const ProjectedPool::Point& p) { return p.z <= pool.zmin[p.cell] * (1 + tol); }), own,
      need, ridge);
  for (int round = 0; round < 4 && a.ok; ++round) {
    const double s = a.scale, t = a.shift;
    const DepthAlignment refined = FitWithOwn(CellSamples(pool,
                                                          [&](const ProjectedPool::Point& p) {
                                                            const double expected = s * p.prior + t;
                                                            return std::abs(p.z - expected) <= tol * expected;
                                                          }),
                                              own, need, ridge);
    if (!refined.ok) break;
    const bool settled = std::abs(refined.scale - s) * refined.median_depth + std::abs(refined.shift - t) <
                         1e-4 * refined.median_depth;
    a = refined;
    if (settled) break;
  }
  return a;
}

// One Jacobi round of multi-view consensus: every anchored frame is re-fitted against the other
// anchored frames' targets, the points within `tol` of its current target (a window centred on the
// surface it sees), and its own SfM points: first the global affine fit, then (o.smooth_map) the
// smooth map regularised towards it. All frames are fitted to the targets of the round before.
void ConsensusRound(const Dataset& ds, const std::vector<int>& views, const DepthAnchoringOptions& o,
                    const std::vector<std::vector<DepthSample>>* extra,
                    const AffineRidge& ridge, DepthAnchoring* out) {
  std::vector<int> anchored;
  for (int v : views)
    if (out->frames[v].anchored()) anchored.push_back(v);
  const double tol = out->relative_tolerance;
  std::vector<FrameDepthAnchor> fits(anchored.size());
  std::vector<BackProjectedTargets> back_projected;
  BackProjectTargets(ds, anchored, out->frames, o.cell_px, &back_projected);
#pragma omp parallel for schedule(dynamic, 1)
  for (size_t i = 0; i < anchored.size(); ++i) {
    if (InterruptRequested()) continue;
    const int v = anchored[i];
    const FrameDepthAnchor& current = out->frames[v];
    const ProjectedPool projected = ProjectPool(
        ds, v, PoolFor(ds, v, anchored, back_projected, o.max_pool_frames), back_projected, o.cell_px);
    std::vector<DepthSample> samples = CellSamples(projected, [&](const ProjectedPool::Point& p) {
      const double expected = CurrentDepth(current, p.x, p.y, p.prior);
      return std::abs(p.z - expected) <= tol * expected;
    });
    const std::vector<DepthSample> own = OwnSamples(ds, v, extra);
    samples.insert(samples.end(), own.begin(), own.end());
    FrameDepthAnchor& f = fits[i];
    f.fit = FitWithOwn(samples, {}, o.min_points, ridge);
    if (!f.fit.ok || !o.smooth_map) continue;
    const Intrinsics& k = ds.frames[v].camera.intrinsics;  // the prior's size (dataset.h)
    f.map = FitSmoothAffine(samples, k.width, k.height, f.fit, o.smooth);
  }
  ThrowIfInterrupted("the depth anchoring");
  for (size_t i = 0; i < anchored.size(); ++i) {
    FrameDepthAnchor& a = out->frames[anchored[i]];
    if (!fits[i].fit.ok) continue;
    fits[i].fit.inlier.clear();  // flags of the consensus samples, not of the SfM points
    fits[i].fit.point_ids = std::move(a.fit.point_ids);
    a.fit = std::move(fits[i].fit);
    a.map = std::move(fits[i].map);
  }
}

// Anchors the `unanchored` frames from the anchored ones, round by round (depth_anchoring.h).
void Propagate(const Dataset& ds, const std::vector<int>& views, const DepthAnchoringOptions& o,
               const std::vector<std::vector<DepthSample>>* extra,
               const AffineRidge& ridge, std::vector<int> unanchored, DepthAnchoring* anchoring) {
  DepthAnchoring& out = *anchoring;
  std::vector<int> pool;
  for (int v : views)
    if (out.frames[v].round == 0) pool.push_back(v);
  // A pool frame's target does not change here: each is back-projected once, when it joins.
  std::vector<BackProjectedTargets> back_projected;
  BackProjectTargets(ds, pool, out.frames, o.cell_px, &back_projected);
  for (int round = 1; round <= o.max_rounds && !unanchored.empty(); ++round) {
    std::vector<DepthAlignment> fits(unanchored.size());
#pragma omp parallel for schedule(dynamic, 1)
    for (size_t i = 0; i < unanchored.size(); ++i) {
      if (InterruptRequested()) continue;
      const int v = unanchored[i];
      const ProjectedPool projected =
          ProjectPool(ds, v, PoolFor(ds, v, pool, back_projected, o.max_pool_frames), back_projected, o.cell_px);
      const std::vector<DepthSample> own = OwnSamples(ds, v, extra);
      const int need =
          std::max(o.min_points, static_cast<int>(std::ceil(o.min_cell_fraction * projected.valid_cells)));
      fits[i] = PropagatedFit(projected, own, out.relative_tolerance, need, ridge);
    }
    ThrowIfInterrupted("the depth anchoring");
    std::vector<int> still;
    for (size_t i = 0; i < unanchored.size(); ++i) {
      const int v = unanchored[i];
      FrameDepthAnchor& a = out.frames[v];
      a.fit = fits[i];
      a.fit.inlier.clear();
      if (!a.fit.ok) {
        still.push_back(v);
        continue;
      }
      a.round = round;
      ++out.by_propagation;
      LogDebug("depth anchoring: frame ", ds.frames[v].name, " anchored in round ", round, " from ", a.fit.inliers,
               " of ", a.fit.points, " samples (scale ", a.fit.scale, ", shift ", a.fit.shift, ")");
    }
    if (still.size() == unanchored.size()) break;
    std::vector<int> joined;
    for (int v : unanchored)
      if (out.frames[v].round == round) joined.push_back(v);
    BackProjectTargets(ds, joined, out.frames, o.cell_px, &back_projected);
    pool.insert(pool.end(), joined.begin(), joined.end());
    unanchored = std::move(still);
  }
}

}  // namespace

float FrameDepthAnchor::TargetAt(int x, int y, float prior) const {
  if (!(prior > 0)) return 0;
  // As a float32 tensor op computes scale * prior + shift, so that the target is what it was when
  // it was held as a map.
  if (map.empty()) return static_cast<float>(fit.scale) * prior + static_cast<float>(fit.shift);
  return static_cast<float>(map.Apply(x + 0.5, y + 0.5, prior));
}

torch::Tensor FrameDepthAnchor::Target(const Frame& frame) const {
  if (!anchored()) return {};
  const torch::Tensor prior = frame.Depth().contiguous();
  torch::Tensor target = torch::empty_like(prior);
  const float* p = prior.data_ptr<float>();
  float* t = target.data_ptr<float>();
  const int h = static_cast<int>(prior.size(0)), w = static_cast<int>(prior.size(1));
  // By rows in parallel: the training loop builds the step's target every step (1.5 ms serial at
  // 384x288 with a smooth map).
  at::parallel_for(0, h, 16, [&](int64_t y0, int64_t y1) {
    for (int64_t y = y0; y < y1; ++y)
      for (int x = 0; x < w; ++x) t[y * w + x] = TargetAt(x, static_cast<int>(y), p[y * w + x]);
  });
  return target;
}

void DepthAnchoringOptions::Validate() const {
  ATLASGS_CHECK(min_points >= 3, "depth anchoring: min_points must be >= 3, got ", min_points);
  ATLASGS_CHECK(cell_px >= 1, "depth anchoring: cell_px must be >= 1, got ", cell_px);
  ATLASGS_CHECK(min_cell_fraction >= 0 && min_cell_fraction <= 1, "depth anchoring: min_cell_fraction in [0, 1]");
  ATLASGS_CHECK(ridge >= 0, "depth anchoring: ridge must be >= 0");
  ATLASGS_CHECK(max_rounds >= 0, "depth anchoring: max_rounds must be >= 0");
  ATLASGS_CHECK(max_pool_frames >= 1, "depth anchoring: max_pool_frames must be >= 1, got ", max_pool_frames);
}

void PriorCloudOptions::Validate() const {
  ATLASGS_CHECK(stride_px >= 1, "prior cloud: stride_px must be >= 1, got ", stride_px);
  ATLASGS_CHECK(cell_size > 0, "prior cloud: cell_size must be > 0, got ", cell_size);
}

std::string DepthAnchoring::Summary() const {
  std::string s = StrCat(by_sfm + by_propagation, "/", with_depth, " training frames anchored: ", by_sfm,
                         " by their SfM points");
  if (by_sfm > 0) s += StrCat(" (median inlier RMS ", median_sfm_rms, ")");
  s += StrCat(", ", by_propagation, " by propagation from anchored frames");
  const int64_t outliers = std::count(sfm_outlier.begin(), sfm_outlier.end(), 1);
  if (outliers > 0) s += StrCat("; ", outliers, " SfM points rejected by every anchored frame that sees them");
  return s;
}

std::vector<DepthSample> FloorPlaneSamples(const Frame& frame, const Eigen::Vector3d& up, double floor_offset,
                                           int stride_px, int max_samples) {
  ATLASGS_CHECK(stride_px >= 1 && max_samples >= 0, "floor plane samples: stride ", stride_px, ", max ", max_samples);
  std::vector<DepthSample> samples;
  if (!frame.HasDepth() || !frame.HasSemantics()) return samples;
  const torch::Tensor prior_t = frame.Depth().contiguous();  // owns the data the view points into
  const DepthMap prior = View(prior_t);
  const torch::Tensor prob_t = frame.SemanticProb().contiguous();
  const float* prob = prob_t.data_ptr<float>();
  const Intrinsics& k = frame.camera.intrinsics;
  const Eigen::Matrix3d world_from_cam = frame.camera.cam_from_world.rotation.transpose();
  const Eigen::Vector3d n = up.normalized(), c = frame.camera.Center();
  const double height = floor_offset - n.dot(c);  // signed: negative when the camera is above the floor
  const double min_sin = std::sin(10.0 * M_PI / 180);
  for (int y = stride_px / 2; y < prior.height; y += stride_px)
    for (int x = stride_px / 2; x < prior.width; x += stride_px) {
      const float p = prior.At(x, y);
      if (!(p > 0) || !(prob[(int64_t(y) * prior.width + x) * kNumSemanticClasses + kFloor] > 0.5f)) continue;
      // The ray through the pixel centre, with z = 1 in the camera: depth z is its parameter.
      const Eigen::Vector3d ray_cam((x + 0.5 - k.cx) / k.fx, (y + 0.5 - k.cy) / k.fy, 1.0);
      const double along = n.dot(world_from_cam * ray_cam);
      if (std::abs(along) < min_sin * ray_cam.norm()) continue;
      const double z = height / along;
      if (z > 0 && std::isfinite(z)) samples.push_back({p, z, x + 0.5, y + 0.5});
    }
  if (static_cast<int>(samples.size()) <= max_samples) return samples;
  std::vector<DepthSample> kept;
  for (int i = 0; i < max_samples; ++i) kept.push_back(samples[i * samples.size() / max_samples]);
  return kept;
}

DepthAnchoring AnchorDepthPriors(const Dataset& ds, const std::vector<int>& views, const DepthAnchoringOptions& o,
                                 const std::vector<std::vector<DepthSample>>* extra) {
  o.Validate();
  DepthAnchoring out;
  out.frames.resize(ds.frames.size());
  out.sfm_outlier.assign(ds.points.size(), 0);
  std::vector<int> kept(ds.points.size(), 0), rejected(ds.points.size(), 0);
  std::vector<double> rms, relative_rms, scales, shifts;
  std::vector<int> unanchored;
  for (int v : views) {
    ThrowIfInterrupted("the depth anchoring");
    const Frame& f = ds.frames[v];
    if (!f.HasDepth()) continue;
    ++out.with_depth;
    FrameDepthAnchor& a = out.frames[v];
    static const std::vector<DepthSample> kNone;
    a.fit = FitDepthPriorToPoints(f, v, ds.points, o.min_points, extra ? (*extra)[v] : kNone);
    if (!a.fit.ok) {
      LogDebug("depth anchoring: frame ", f.name, " has ", a.fit.points, " SfM points (", a.fit.inliers, " inliers)");
      unanchored.push_back(v);
      continue;
    }
    a.round = 0;
    ++out.by_sfm;
    rms.push_back(a.fit.rms);
    relative_rms.push_back(a.fit.rms / std::max(a.fit.median_depth, 1e-9));
    scales.push_back(a.fit.scale);
    shifts.push_back(a.fit.shift);
    for (size_t i = 0; i < a.fit.point_ids.size(); ++i) ++(a.fit.inlier[i] ? kept : rejected)[a.fit.point_ids[i]];
  }
  for (size_t i = 0; i < ds.points.size(); ++i) out.sfm_outlier[i] = rejected[i] > 0 && kept[i] == 0;
  out.median_sfm_rms = Median(rms);
  // Three standard deviations of the SfM fits' relative error, within [1 %, 10 %]: below 1 % the
  // layer test would split one surface seen by two frames; above 10 % it stops telling layers apart.
  out.relative_tolerance = std::clamp(3 * Median(relative_rms), 0.01, 0.1);
  if (out.by_sfm == 0) return out;

  const AffineRidge ridge{o.ridge, Median(scales), Median(shifts)};
  if (o.propagate) Propagate(ds, views, o, extra, ridge, std::move(unanchored), &out);
  for (int round = 0; round < o.consensus_rounds; ++round) ConsensusRound(ds, views, o, extra, ridge, &out);
  return out;
}

PointCloud PriorDepthCloud(const Dataset& ds, const DepthAnchoring& anchoring,
                           const std::vector<Eigen::Vector3d>& existing, const PriorCloudOptions& o,
                           std::vector<int>* classes) {
  o.Validate();
  std::vector<int> anchored;
  for (size_t v = 0; v < anchoring.frames.size(); ++v)
    if (anchoring.frames[v].anchored()) anchored.push_back(static_cast<int>(v));
  const double tol = anchoring.relative_tolerance;
  struct Confirmed {
    Eigen::Vector3d xyz;
    Eigen::Vector3f rgb;
    Eigen::Vector4f votes;  // confidence-weighted class probabilities of the pixel (0 without semantics)
  };
  std::vector<std::vector<Confirmed>> confirmed(anchored.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (size_t i = 0; i < anchored.size(); ++i) {
    if (InterruptRequested()) continue;
    const int f = anchored[i];
    const Frame& frame = ds.frames[f];
    const torch::Tensor image = frame.Image().contiguous();
    const float* rgb = image.data_ptr<float>();
    const int64_t width = image.size(1);
    const torch::Tensor prob = frame.HasSemantics() ? frame.SemanticProb().contiguous() : torch::Tensor();
    const torch::Tensor conf = frame.HasSemantics() ? frame.SemanticConf().contiguous() : torch::Tensor();
    const torch::Tensor target = anchoring.frames[f].Target(frame);
    ForEachBackProjected(frame.camera, View(target), o.stride_px,
                         [&](const Eigen::Vector3d& X, int px, int py) {
                           for (int g : anchored) {
                             if (g == f) continue;
                             const Frame& other = ds.frames[g];
                             const Eigen::Vector3d p = other.camera.Project(X);
                             int x, y;
                             if (!PixelOf(p, other.camera.intrinsics.width, other.camera.intrinsics.height, &x, &y))
                               continue;
                             const float z = anchoring.frames[g].TargetAt(x, y, other.DepthAt(x, y));
                             if (z > 0 && std::abs(p.z() - z) <= tol * p.z()) {
                               const int64_t pix = py * width + px;
                               const float* c = rgb + 3 * pix;
                               Eigen::Vector4f votes = Eigen::Vector4f::Zero();
                               if (prob.defined()) {
                                 const float* pr = prob.data_ptr<float>() + 4 * pix;
                                 votes = conf.data_ptr<float>()[pix] * Eigen::Vector4f(pr[0], pr[1], pr[2], pr[3]);
                               }
                               confirmed[i].push_back({X, Eigen::Vector3f(c[0], c[1], c[2]), votes});
                               return;
                             }
                           }
                         });
  }
  ThrowIfInterrupted("the prior point cloud");
  using Key = std::array<int64_t, 3>;
  auto key = [&](const Eigen::Vector3d& p) {
    return Key{static_cast<int64_t>(std::floor(p.x() / o.cell_size)), static_cast<int64_t>(std::floor(p.y() / o.cell_size)),
               static_cast<int64_t>(std::floor(p.z() / o.cell_size))};
  };
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3f rgb = Eigen::Vector3f::Zero();
    Eigen::Vector4f votes = Eigen::Vector4f::Zero();
    int n = 0;
  };
  std::map<Key, Cell> cells;  // ordered: the output does not depend on the thread count
  std::set<Key> occupied;
  for (const auto& p : existing) occupied.insert(key(p));
  for (const auto& points : confirmed)
    for (const Confirmed& p : points) {
      const Key k = key(p.xyz);
      if (occupied.count(k)) continue;
      Cell& c = cells[k];
      c.sum += p.xyz;
      c.rgb += p.rgb;
      c.votes += p.votes;
      ++c.n;
    }
  PointCloud out;
  if (classes) classes->clear();
  for (const auto& [k, c] : cells) {
    out.xyz.push_back(c.sum / c.n);
    out.rgb.push_back(c.rgb / static_cast<float>(c.n));
    if (!classes) continue;
    int best = -1;
    for (int cls = 0; cls < kNumSemanticClasses; ++cls)
      if (c.votes[cls] > 0 && (best < 0 || c.votes[cls] > c.votes[best])) best = cls;
    classes->push_back(best);
  }
  return out;
}

}  // namespace atlasgs
