#include "atlasgs/train/geometric_labels.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>

#include "atlasgs/util/error.h"
#include "atlasgs/util/median.h"

namespace atlasgs {
namespace {

constexpr uint8_t kVoid = 255;

// The most common value of `heights` in bins of band / 2 (each bin counting its two neighbours),
// refined to the median of the values within `band` of it.
double Mode(const std::vector<double>& heights, double band) {
  const double bin = band / 2;
  std::map<int64_t, int64_t> counts;
  for (double h : heights) ++counts[static_cast<int64_t>(std::floor(h / bin))];
  int64_t best = 0, best_count = -1;
  for (const auto& [b, n] : counts) {
    int64_t sum = n;
    for (int64_t d : {-1, 1}) {
      const auto it = counts.find(b + d);
      if (it != counts.end()) sum += it->second;
    }
    if (sum > best_count) best_count = sum, best = b;
  }
  const double centre = (best + 0.5) * bin;
  std::vector<double> near;
  for (double h : heights)
    if (std::abs(h - centre) <= band) near.push_back(h);
  return Median(near);
}

Eigen::Matrix3d WorldFromCamera(const Frame& f) { return f.camera.cam_from_world.rotation.transpose(); }

// The unit world normal of a prior normal (camera frame, xyz at `n`); false where the prior has none.
bool WorldNormal(const Eigen::Matrix3d& world_from_cam, const float* n, Eigen::Vector3d* out) {
  const Eigen::Vector3d w = world_from_cam * Eigen::Vector3d(n[0], n[1], n[2]);
  if (w.norm() < 0.5) return false;
  *out = w.normalized();
  return true;
}

// n_g . x of the point at metric depth z through pixel (x, y) of frame f, whose centre is `centre`.
double Height(const Eigen::Vector3d& g, const Frame& f, const Eigen::Vector3d& centre, double z, int x, int y) {
  return g.dot(centre + z * f.camera.RayDirectionInWorld(x + 0.5, y + 0.5));
}

}  // namespace

void GeometricLabelOptions::Validate() const {
  ATLASGS_CHECK(max_angle_deg > 0 && max_angle_deg < 45, "geometric labels: max_angle_deg must be in (0, 45)");
  ATLASGS_CHECK(min_ceiling_fraction >= 0 && min_ceiling_fraction < 1,
                "geometric labels: min_ceiling_fraction must be in [0, 1)");
  ATLASGS_CHECK(sample_stride >= 1, "geometric labels: sample_stride must be >= 1");
}

std::string GeometricLabels::Summary() const {
  std::string s = StrCat("gravity (", gravity.x(), ", ", gravity.y(), ", ", gravity.z(), "), floor at ", floor_height,
                         has_ceiling ? StrCat(", ceiling at ", ceiling_height) : std::string(", no ceiling"),
                         " (band ", band, " m, heights from ", frames_with_heights, " frames)");
  const char* names[] = {"wall", "floor", "ceiling", "other", "void"};
  for (size_t c = 0; c < class_shares.size(); ++c) s += StrCat(c ? ", " : "; ", names[c], " ", 100 * class_shares[c], " %");
  return s;
}

Eigen::Vector3d GravityFromUprightCameras(const Dataset& ds) {
  ATLASGS_CHECK(!ds.frames.empty(), "geometric labels: no frames");
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const Frame& f : ds.frames) {
    const Eigen::Matrix3d r = WorldFromCamera(f);
    m += r.col(0) * r.col(0).transpose();
    up -= r.col(1);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m);
  // With one camera (or all facing one way) the x axes span a line and the smallest eigenvector is
  // not unique; the mean up then decides.
  Eigen::Vector3d g = es.eigenvalues()(1) > 1e-6 * es.eigenvalues()(2) ? Eigen::Vector3d(es.eigenvectors().col(0))
                                                                         : up.normalized();
  if (g.dot(up) < 0) g = -g;
  return g.normalized();
}

GeometricLabels LabelFromGeometry(const Dataset& ds, const DepthAnchoring& anchoring, const GeometricLabelOptions& o) {
  o.Validate();
  GeometricLabels out;
  const double cos_h = std::cos(o.max_angle_deg * M_PI / 180), sin_v = std::sin(o.max_angle_deg * M_PI / 180);

  // 1. Gravity: upright cameras, refined on the horizontal surfaces' normals.
  Eigen::Vector3d g = GravityFromUprightCameras(ds);
  for (int iter = 0; iter < 3; ++iter) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
    int64_t n = 0;
    for (const Frame& f : ds.frames) {
      if (!f.HasNormal()) continue;
      const torch::Tensor normal = f.Normal().contiguous();
      const float* p = normal.data_ptr<float>();
      const int h = static_cast<int>(normal.size(0)), w = static_cast<int>(normal.size(1));
      const Eigen::Matrix3d r = WorldFromCamera(f);
      for (int y = 0; y < h; y += o.sample_stride)
        for (int x = 0; x < w; x += o.sample_stride) {
          Eigen::Vector3d nw;
          if (!WorldNormal(r, p + 3 * (static_cast<int64_t>(y) * w + x), &nw) || std::abs(nw.dot(g)) < cos_h) continue;
          m += nw * nw.transpose();
          ++n;
        }
    }
    if (n < 100) break;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m);
    Eigen::Vector3d refined = es.eigenvectors().col(2);
    if (refined.dot(g) < 0) refined = -refined;
    g = refined.normalized();
  }
  out.gravity = g;

  // 2-3. Heights of the horizontal surfaces; floor and ceiling.
  std::vector<double> camera_heights, depths;
  for (const Frame& f : ds.frames) camera_heights.push_back(g.dot(f.camera.Center()));
  std::sort(camera_heights.begin(), camera_heights.end());
  const double lowest_camera = camera_heights.front();
  const double camera_p10 = camera_heights[camera_heights.size() / 10];
  const double camera_p90 = camera_heights[std::min(camera_heights.size() - 1, camera_heights.size() * 9 / 10)];
  std::vector<double> up_heights, down_heights;
  int64_t sampled = 0;
  for (size_t v = 0; v < ds.frames.size(); ++v) {
    const Frame& f = ds.frames[v];
    if (!f.HasNormal() || v >= anchoring.frames.size() || !anchoring.frames[v].anchored()) continue;
    ++out.frames_with_heights;
    const torch::Tensor normal = f.Normal().contiguous(), target = anchoring.frames[v].Target(f);
    const float* pn = normal.data_ptr<float>();
    const float* pt = target.data_ptr<float>();
    const int h = static_cast<int>(target.size(0)), w = static_cast<int>(target.size(1));
    const Eigen::Matrix3d r = WorldFromCamera(f);
    const Eigen::Vector3d centre = f.camera.Center();
    for (int y = o.sample_stride / 2; y < h; y += o.sample_stride)
      for (int x = o.sample_stride / 2; x < w; x += o.sample_stride) {
        const int64_t i = static_cast<int64_t>(y) * w + x;
        const float z = pt[i];
        if (!(z > 0)) continue;
        ++sampled;
        depths.push_back(z);
        Eigen::Vector3d nw;
        if (!WorldNormal(r, pn + 3 * i, &nw)) continue;
        const double c = nw.dot(g);
        const double height = Height(g, f, centre, z, x, y);
        if (c > cos_h && height < lowest_camera) up_heights.push_back(height);
        if (c < -cos_h && height > camera_p90) down_heights.push_back(height);
      }
  }
  out.band = std::max(0.05, anchoring.relative_tolerance * Median(depths));
  if (!up_heights.empty()) out.floor_height = Mode(up_heights, out.band);
  if (static_cast<double>(down_heights.size()) >= o.min_ceiling_fraction * sampled && !down_heights.empty()) {
    out.ceiling_height = Mode(down_heights, out.band);
    out.has_ceiling = out.ceiling_height > camera_p10;
  }
  const bool has_floor = !up_heights.empty();

  // 4. Labels, every pixel of every frame with a normal prior.
  std::vector<int64_t> counts(5, 0);
  out.labels.resize(ds.frames.size());
  for (size_t v = 0; v < ds.frames.size(); ++v) {
    const Frame& f = ds.frames[v];
    if (!f.HasNormal()) continue;
    const torch::Tensor normal = f.Normal().contiguous();
    const bool metric = v < anchoring.frames.size() && anchoring.frames[v].anchored();
    const torch::Tensor target = metric ? anchoring.frames[v].Target(f) : torch::Tensor();
    const float* pn = normal.data_ptr<float>();
    const float* pt = metric ? target.data_ptr<float>() : nullptr;
    const int h = static_cast<int>(normal.size(0)), w = static_cast<int>(normal.size(1));
    const Eigen::Matrix3d r = WorldFromCamera(f);
    const Eigen::Vector3d centre = f.camera.Center();
    std::vector<uint8_t>& labels = out.labels[v];
    labels.assign(static_cast<size_t>(w) * h, kVoid);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int64_t i = static_cast<int64_t>(y) * w + x;
        Eigen::Vector3d nw;
        uint8_t label = kVoid;
        if (WorldNormal(r, pn + 3 * i, &nw)) {
          const double c = nw.dot(g);
          label = 3;  // other
          if (std::abs(c) < sin_v) {
            label = 0;
          } else if (metric && pt[i] > 0 && (c > cos_h || c < -cos_h)) {
            const double height = Height(g, f, centre, pt[i], x, y);
            if (c > cos_h && has_floor && std::abs(height - out.floor_height) <= out.band) label = 1;
            if (c < -cos_h && out.has_ceiling && std::abs(height - out.ceiling_height) <= out.band) label = 2;
          }
        }
        labels[i] = label;
        ++counts[label == kVoid ? 4 : label];
      }
  }
  int64_t total = 0;
  for (int64_t n : counts) total += n;
  if (total > 0)
    for (int64_t n : counts) out.class_shares.push_back(static_cast<double>(n) / total);
  return out;
}

}  // namespace atlasgs
