#include "atlasgs/atlanta/floor_refine.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

#include "atlasgs/util/error.h"
#include "atlasgs/util/median.h"

namespace atlasgs {

namespace {


struct GreyFrame {
  int width = 0, height = 0;
  std::vector<float> grey;
  Camera camera;

  // Bilinear at COLMAP pixel coordinates (pixel centres at + 0.5); false outside.
  bool Sample(double u, double v, float* out) const {
    const double x = u - 0.5, y = v - 0.5;
    if (!(x >= 0 && y >= 0 && x <= width - 1.001 && y <= height - 1.001)) return false;
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const float a = static_cast<float>(x - x0), b = static_cast<float>(y - y0);
    const float* p = grey.data() + static_cast<size_t>(y0) * width + x0;
    *out = (1 - a) * (1 - b) * p[0] + a * (1 - b) * p[1] + (1 - a) * b * p[width] + a * b * p[width + 1];
    return true;
  }
};

GreyFrame ToGrey(const Frame& f) {
  GreyFrame g;
  g.camera = f.camera;
  g.width = f.camera.intrinsics.width;
  g.height = f.camera.intrinsics.height;
  const torch::Tensor img = f.Image().contiguous();
  const float* p = img.data_ptr<float>();
  g.grey.resize(static_cast<size_t>(g.width) * g.height);
  for (size_t i = 0; i < g.grey.size(); ++i) g.grey[i] = 0.299f * p[3 * i] + 0.587f * p[3 * i + 1] + 0.114f * p[3 * i + 2];
  return g;
}

// A reference patch: its rays (world, unit z in the camera) and its zero-mean, unit-norm grey values.
struct Patch {
  std::vector<Eigen::Vector3d> rays;
  std::vector<float> values;
};

struct Pair {
  int ref = 0, other = 0;       // indices into the grey frames
  std::vector<int> patches;     // the ref's patches that land inside `other` at the estimated plane
};

// The plane n . x = n . pivot + s.
struct Plane {
  Eigen::Vector3d n;
  double s = 0;
};

class Sweep {
 public:
  Sweep(std::vector<GreyFrame> frames, std::vector<std::vector<Patch>> patches, std::vector<Pair> pairs,
        const Eigen::Vector3d& pivot, double max_distance)
      : frames_(std::move(frames)), patches_(std::move(patches)), pairs_(std::move(pairs)), pivot_(pivot),
        max_distance_(max_distance) {}

  // Mean 1 - NCC over each pair's patches; a patch that leaves the other frame at this plane counts
  // as uninformative (1).
  double Score(const Plane& plane) const {
    double sum = 0;
    int64_t total = 0;
#pragma omp parallel for schedule(dynamic) reduction(+ : sum, total)
    for (size_t p = 0; p < pairs_.size(); ++p) {
      const GreyFrame& ref = frames_[pairs_[p].ref];
      const GreyFrame& other = frames_[pairs_[p].other];
      const Eigen::Vector3d c = ref.camera.Center();
      const double height = plane.n.dot(pivot_) + plane.s - plane.n.dot(c);
      std::vector<float> warped;
      for (int index : pairs_[p].patches) {
        const Patch& patch = patches_[pairs_[p].ref][index];
        ++total;
        if (!Warp(patch, c, height, plane.n, other, &warped)) {
          sum += 1.0;
          continue;
        }
        sum += 1.0 - Ncc(patch.values, warped);
      }
    }
    return total > 0 ? sum / total : 2.0;
  }

  // The patch's rays through the plane at `height` (n . x - n . c) below the ref's centre `c`, sampled in `other`.
  bool Warp(const Patch& patch, const Eigen::Vector3d& c, double height, const Eigen::Vector3d& n,
            const GreyFrame& other, std::vector<float>* warped) const {
    warped->clear();
    for (const Eigen::Vector3d& r : patch.rays) {
      const double t = height / n.dot(r);
      if (!(t > 0 && t * r.norm() < max_distance_)) return false;
      const Eigen::Vector3d x = other.camera.Project(c + t * r);
      float g = 0;
      if (x.z() <= 0 || !other.Sample(x.x(), x.y(), &g)) return false;
      warped->push_back(g);
    }
    return true;
  }

  static double Ncc(const std::vector<float>& reference, const std::vector<float>& warped) {
    double mean = 0;
    for (float g : warped) mean += g;
    mean /= warped.size();
    double dot = 0, norm = 0;
    for (size_t k = 0; k < warped.size(); ++k) {
      const double b = warped[k] - mean;
      dot += reference[k] * b;
      norm += b * b;
    }
    return norm > 1e-12 ? dot / std::sqrt(norm) : 0.0;
  }

  // Each pair's patches that land inside its other frame at `plane`; pairs left with none are dropped.
  void SelectPatches(const Plane& plane) {
    std::vector<float> warped;
    std::vector<Pair> kept;
    for (Pair& pair : pairs_) {
      const GreyFrame& ref = frames_[pair.ref];
      const Eigen::Vector3d c = ref.camera.Center();
      const double height = plane.n.dot(pivot_) + plane.s - plane.n.dot(c);
      pair.patches.clear();
      for (size_t i = 0; i < patches_[pair.ref].size(); ++i)
        if (Warp(patches_[pair.ref][i], c, height, plane.n, frames_[pair.other], &warped))
          pair.patches.push_back(static_cast<int>(i));
      if (!pair.patches.empty()) kept.push_back(std::move(pair));
    }
    pairs_.swap(kept);
  }

  int samples() const {
    int n = 0;
    for (const auto& p : pairs_) n += static_cast<int>(p.patches.size());
    return n;
  }
  int pairs() const { return static_cast<int>(pairs_.size()); }

  // Per reference frame, the `count` pairs with the most patches.
  void KeepBestNeighbours(int count) {
    std::stable_sort(pairs_.begin(), pairs_.end(), [](const Pair& a, const Pair& b) {
      return a.ref != b.ref ? a.ref < b.ref : a.patches.size() > b.patches.size();
    });
    std::vector<Pair> kept;
    for (size_t i = 0; i < pairs_.size(); ++i)
      if (i < static_cast<size_t>(count) || pairs_[i - count].ref != pairs_[i].ref) kept.push_back(std::move(pairs_[i]));
    pairs_.swap(kept);
  }

 private:
  std::vector<GreyFrame> frames_;
  std::vector<std::vector<Patch>> patches_;
  std::vector<Pair> pairs_;
  Eigen::Vector3d pivot_;
  double max_distance_;
};

// The best of `values` by `score`, refined by a parabola through it and its neighbours; `at_edge` when
// the best is the first or last value.
double BestOf(const std::vector<double>& values, const std::vector<double>& scores, bool* at_edge) {
  const size_t k = static_cast<size_t>(std::min_element(scores.begin(), scores.end()) - scores.begin());
  *at_edge = k == 0 || k + 1 == values.size();
  if (*at_edge) return values[k];
  const double a = scores[k - 1], b = scores[k], c = scores[k + 1], den = a - 2 * b + c;
  const double shift = den > 1e-12 ? std::clamp(0.5 * (a - c) / den, -0.5, 0.5) : 0.0;
  return values[k] + shift * (values[k + 1] - values[k]);
}

std::vector<double> Steps(double centre, double half_width, double step) {
  std::vector<double> v;
  const int n = static_cast<int>(std::lround(half_width / step));
  for (int i = -n; i <= n; ++i) v.push_back(centre + i * step);
  return v;
}

}  // namespace

void FloorRefineOptions::Validate() const {
  ATLASGS_CHECK(search > 0 && coarse_step > 0 && coarse_step < search, "floor refinement: need 0 < coarse_step < search");
  ATLASGS_CHECK(max_tilt >= 0 && tilt_rounds >= 0 && patch_radius >= 1 && pixel_stride >= 1 && max_frames >= 1 &&
                    neighbours >= 1,
                "floor refinement: invalid options");
}

FloorRefineResult RefineFloorPlane(const Dataset& dataset, const std::vector<int>& frames, const Eigen::Vector3d& up,
                                   double floor_offset, const FloorRefineOptions& o) {
  o.Validate();
  FloorRefineResult result;
  result.up = up.normalized();
  result.offset = floor_offset;
  std::vector<int> usable;
  for (int v : frames)
    if (dataset.frames[v].HasImage() && dataset.frames[v].HasSemantics()) usable.push_back(v);
  if (usable.size() < 2) {
    result.note = "fewer than 2 frames with images and semantic priors";
    return result;
  }
  // Reference frames evenly spread; every usable frame may be a neighbour.
  std::vector<int> refs;
  const size_t m = std::min(usable.size(), static_cast<size_t>(o.max_frames));
  for (size_t j = 0; j < m; ++j) refs.push_back(usable[m == 1 ? 0 : j * (usable.size() - 1) / (m - 1)]);
  std::vector<int> grey_of(dataset.frames.size(), -1);
  std::vector<GreyFrame> grey;
  auto grey_index = [&](int v) {
    if (grey_of[v] < 0) grey_of[v] = static_cast<int>(grey.size()), grey.push_back(ToGrey(dataset.frames[v]));
    return grey_of[v];
  };
  // Candidate pairs: each reference frame with every other usable frame at least min_baseline away;
  // after the patches are known, each keeps the `neighbours` frames that see most of them.
  std::vector<Pair> pairs;
  for (int r : refs) grey_index(r);
  for (int r : refs)
    for (int v : usable)
      if (v != r && (dataset.frames[v].camera.Center() - dataset.frames[r].camera.Center()).norm() >= o.min_baseline)
        pairs.push_back({grey_of[r], grey_index(v), {}});
  // Floor-labelled, textured patches of the reference frames, at a usable angle to the plane.
  std::vector<std::vector<Patch>> patches(grey.size());
  const double min_sin = std::sin(o.min_ray_angle_deg * M_PI / 180);
  for (int r : refs) {
    const Frame& f = dataset.frames[r];
    const GreyFrame& g = grey[grey_of[r]];
    const torch::Tensor prob = f.SemanticProb().contiguous();
    const float* pr = prob.data_ptr<float>();
    const torch::Tensor sky = f.HasSky() ? f.Sky().contiguous() : torch::Tensor();
    const torch::Tensor mask = f.HasMask() ? f.Mask().contiguous() : torch::Tensor();
    const int w = g.width, h = g.height, pr_r = o.patch_radius;
    for (int y = pr_r; y < h - pr_r; y += o.pixel_stride)
      for (int x = pr_r; x < w - pr_r; x += o.pixel_stride) {
        const size_t i = static_cast<size_t>(y) * w + x;
        const float* p = pr + 4 * i;
        if (p[kFloor] < o.min_floor_prob || std::max({p[0], p[2], p[3]}) > p[kFloor]) continue;
        if (sky.defined() && sky.data_ptr<float>()[i] > 0.5f) continue;
        if (mask.defined() && mask.data_ptr<float>()[i] < 0.5f) continue;
        const Eigen::Vector3d centre_ray = f.camera.RayDirectionInWorld(x + 0.5, y + 0.5);
        if (std::abs(result.up.dot(centre_ray.normalized())) < min_sin) continue;
        Patch patch;
        double mean = 0;
        for (int dy = -pr_r; dy <= pr_r; ++dy)
          for (int dx = -pr_r; dx <= pr_r; ++dx) {
            patch.rays.push_back(f.camera.RayDirectionInWorld(x + dx + 0.5, y + dy + 0.5));
            patch.values.push_back(g.grey[static_cast<size_t>(y + dy) * w + x + dx]);
            mean += patch.values.back();
          }
        mean /= patch.values.size();
        double norm = 0;
        for (float& v : patch.values) v -= static_cast<float>(mean), norm += v * v;
        if (std::sqrt(norm / patch.values.size()) < o.min_patch_std) continue;
        for (float& v : patch.values) v /= static_cast<float>(std::sqrt(norm));
        patches[grey_of[r]].push_back(std::move(patch));
      }
  }
  // Pivot: the mean of the patches' centres on the estimated plane, so that a tilt about it leaves
  // the plane's mean height at the data where it was and the offset and tilt sweeps do not fight.
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();
  int64_t centres = 0;
  for (int r : refs) {
    const Eigen::Vector3d c = dataset.frames[r].camera.Center();
    for (const Patch& patch : patches[grey_of[r]]) {
      const Eigen::Vector3d& ray = patch.rays[patch.rays.size() / 2];
      pivot += c + (floor_offset - result.up.dot(c)) / result.up.dot(ray) * ray;
      ++centres;
    }
  }
  if (centres == 0) {
    result.note = "no textured floor patch";
    return result;
  }
  pivot /= static_cast<double>(centres);
  Sweep sweep(std::move(grey), std::move(patches), std::move(pairs), pivot, o.max_distance);
  sweep.SelectPatches({result.up, 0.0});
  sweep.KeepBestNeighbours(o.neighbours);
  result.samples = sweep.samples();
  result.pairs = sweep.pairs();
  if (result.samples < 100) {
    result.note = StrCat("only ", result.samples, " textured floor patches");
    return result;
  }
  Plane plane{result.up, 0.0};
  result.score_before = sweep.Score(plane);
  auto sweep_offset = [&](double half, double step, bool* edge, double* median) {
    const std::vector<double> s = Steps(plane.s, half, step);
    std::vector<double> scores;
    for (double v : s) scores.push_back(sweep.Score({plane.n, v}));
    if (median) *median = Median(scores);
    plane.s = BestOf(s, scores, edge);
  };
  bool edge = false;
  sweep_offset(o.search, o.coarse_step, &edge, &result.sweep_median);
  if (edge) {
    result.note = StrCat("the best offset lies at the edge of the +-", o.search, " m search");
    return result;
  }
  sweep_offset(2 * o.coarse_step, 0.001, &edge, nullptr);
  // Tilts about two axes orthogonal to the normal, each followed by the fine offset sweep.
  Eigen::Vector3d e1 = result.up.unitOrthogonal(), e2 = result.up.cross(e1);
  for (int round = 0; round < o.tilt_rounds && o.max_tilt > 0; ++round) {
    for (const Eigen::Vector3d& axis : {e1, e2}) {
      const std::vector<double> angles = Steps(0.0, o.max_tilt, 0.001);
      std::vector<double> scores;
      for (double a : angles) scores.push_back(sweep.Score({(plane.n + a * axis).normalized(), plane.s}));
      bool tilt_edge = false;
      const double a = BestOf(angles, scores, &tilt_edge);
      plane.n = (plane.n + a * axis).normalized();
    }
    e1 = plane.n.unitOrthogonal(), e2 = plane.n.cross(e1);
    sweep_offset(2 * o.coarse_step, 0.001, &edge, nullptr);
  }
  result.score_after = sweep.Score(plane);
  if (result.sweep_median - result.score_after < o.min_contrast) {
    result.note = StrCat("no clear optimum (best 1 - NCC ", result.score_after, " against the sweep's median ",
                         result.sweep_median, ")");
    return result;
  }
  result.applied = true;
  result.up = plane.n;
  result.offset = plane.n.dot(pivot) + plane.s;
  result.offset_change = plane.s;
  result.tilt_change_deg = std::acos(std::clamp(plane.n.dot(up.normalized()), -1.0, 1.0)) * 180 / M_PI;
  result.note = StrCat("floor moved ", plane.s * 100, " cm along the normal at the floor patches' centre, tilted ",
                       result.tilt_change_deg, " deg; 1 - NCC ", result.score_before, " -> ", result.score_after,
                       " (sweep median ", result.sweep_median, "), ", result.samples, " patches, ", result.pairs,
                       " frame pairs");
  return result;
}

}  // namespace atlasgs
