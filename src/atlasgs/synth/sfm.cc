#include "atlasgs/synth/sfm.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "atlasgs/synth/noise.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

using synth_noise::Gaussian;
using synth_noise::Hash;
using synth_noise::Unit;

struct Observation {
  int view;
  Eigen::Vector2d xy;
};

struct Candidate {
  int view = 0;
  Eigen::Vector2d xy;       // keypoint in the reference view
  Eigen::Vector3d point;    // exact surface point
  int face = -1;
  std::vector<Observation> track;  // filled in parallel
};

}  // namespace

std::vector<float> CornerResponse(const ImageU8& rgb) {
  const int w = rgb.width, h = rgb.height;
  std::vector<float> gray(static_cast<size_t>(w) * h), gx(gray.size(), 0.f), gy(gray.size(), 0.f);
  for (size_t p = 0; p < gray.size(); ++p)
    gray[p] = (0.299f * rgb.pixels[3 * p] + 0.587f * rgb.pixels[3 * p + 1] + 0.114f * rgb.pixels[3 * p + 2]) / 255.f;
  for (int y = 1; y + 1 < h; ++y)
    for (int x = 1; x + 1 < w; ++x) {
      const size_t p = static_cast<size_t>(y) * w + x;
      gx[p] = 0.5f * (gray[p + 1] - gray[p - 1]);
      gy[p] = 0.5f * (gray[p + w] - gray[p - w]);
    }
  std::vector<float> out(gray.size(), 0.f);
#pragma omp parallel for schedule(static)
  for (int y = 3; y < h - 3; ++y)
    for (int x = 3; x < w - 3; ++x) {
      double a = 0, b = 0, c = 0;
      for (int j = -2; j <= 2; ++j)
        for (int i = -2; i <= 2; ++i) {
          const size_t q = static_cast<size_t>(y + j) * w + x + i;
          a += gx[q] * gx[q];
          b += gx[q] * gy[q];
          c += gy[q] * gy[q];
        }
      const double lmin = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
      out[static_cast<size_t>(y) * w + x] = static_cast<float>(std::max(lmin, 0.0));
    }
  return out;
}

ColmapModel SimulateSfm(const SynthScene& scene, const RayCaster& caster, const std::vector<Camera>& cameras,
                        const std::vector<ImageU8>& images, const std::vector<std::vector<float>>& responses,
                        const std::vector<std::string>& names, const SynthOptions& options, SfmStats* stats) {
  const int num_views = static_cast<int>(cameras.size());
  ATLASGS_CHECK(images.size() == cameras.size() && responses.size() == cameras.size() &&
                    names.size() == cameras.size(),
                "SimulateSfm: cameras, images, responses and names must have the same length");
  const Intrinsics& k = cameras.front().intrinsics;
  const int w = k.width, h = k.height;
  const uint64_t seed = Hash(options.seed, 0x5F3);

  // 1. Keypoints per view, drawn with probability proportional to the corner response.
  std::vector<std::vector<Candidate>> per_view(num_views);
#pragma omp parallel for schedule(dynamic)
  for (int v = 0; v < num_views; ++v) {
    const std::vector<float>& r = responses[v];
    std::vector<double> cdf(r.size());
    double acc = 0;
    for (size_t p = 0; p < r.size(); ++p) cdf[p] = (acc += r[p]);
    if (acc <= 0) continue;
    std::mt19937_64 rng(Hash(seed, 1, v));
    std::uniform_real_distribution<double> u01(0, 1);
    std::vector<uint8_t> taken(r.size(), 0);
    const Eigen::Vector3d origin = cameras[v].Center();
    for (int s = 0; s < options.sfm_candidates_per_view; ++s) {
      const size_t p = std::lower_bound(cdf.begin(), cdf.end(), u01(rng) * acc) - cdf.begin();
      const double jx = u01(rng) - 0.5, jy = u01(rng) - 0.5;
      if (p >= r.size() || taken[p]) continue;
      taken[p] = 1;
      Candidate c;
      c.view = v;
      c.xy = Eigen::Vector2d(static_cast<double>(p % w) + 0.5 + jx, static_cast<double>(p / w) + 0.5 + jy);
      const Eigen::Vector3d dir = cameras[v].RayDirectionInWorld(c.xy.x(), c.xy.y());
      const RayHit hit = caster.Intersect(origin, dir);
      if (!hit.Hit()) continue;
      c.point = origin + hit.t * dir;
      c.face = hit.face;
      per_view[v].push_back(std::move(c));
    }
  }
  std::vector<Candidate> cands;
  for (auto& pv : per_view)
    for (auto& c : pv) cands.push_back(std::move(c));

  // 2. Match every candidate into the other views (visibility, viewing angle, scale, detectability).
#pragma omp parallel for schedule(dynamic, 16)
  for (int64_t i = 0; i < static_cast<int64_t>(cands.size()); ++i) {
    Candidate& c = cands[i];
    const Eigen::Vector3d& n = scene.face_normals[c.face];
    const double z_ref = (cameras[c.view].cam_from_world * c.point).z();
    const float r_ref = responses[c.view][static_cast<size_t>(c.xy.y()) * w + static_cast<size_t>(c.xy.x())];
    c.track.push_back({c.view, c.xy});
    // Views in order of their distance in the sequence (v+1, v-1, v+2, ...), up to the track cap;
    // the track is sorted by view afterwards, so a track below the cap is what matching every view
    // in order gave.
    const int max_offset = std::max(c.view, num_views - 1 - c.view);
    for (int step = 1; static_cast<int>(c.track.size()) < options.sfm_max_track_length; ++step) {
      const int offset = (step + 1) / 2;
      if (offset > max_offset) break;
      const int u = (step % 2 == 1) ? c.view + offset : c.view - offset;
      if (u < 0 || u >= num_views) continue;
      const Eigen::Vector3d proj = cameras[u].Project(c.point);
      if (proj.z() <= 0.05 || proj.x() < 1 || proj.y() < 1 || proj.x() > w - 1 || proj.y() > h - 1) continue;
      const double ratio = proj.z() / z_ref;
      if (ratio < 0.4 || ratio > 2.5) continue;
      const Eigen::Vector3d origin = cameras[u].Center();
      const Eigen::Vector3d dir = cameras[u].RayDirectionInWorld(proj.x(), proj.y());
      if (std::abs(n.dot(dir.normalized())) < 0.2) continue;  // grazing
      const RayHit hit = caster.Intersect(origin, dir);
      if (!hit.Hit() || std::abs(hit.t - proj.z()) > 1e-4 * proj.z() + 1e-6) continue;  // occluded
      const float r_u = responses[u][static_cast<size_t>(proj.y()) * w + static_cast<size_t>(proj.x())];
      if (r_u < 0.3f * r_ref) continue;
      const uint64_t hs = Hash(seed, 2, static_cast<uint64_t>(i), static_cast<uint64_t>(u));
      if (Unit(hs) > 0.85) continue;
      Eigen::Vector2d xy = proj.head<2>() + options.sfm_keypoint_noise_px *
                                                Eigen::Vector2d(Gaussian(Hash(hs, 1)), Gaussian(Hash(hs, 2)));
      xy.x() = std::clamp(xy.x(), 0.0, w - 1e-6);
      xy.y() = std::clamp(xy.y(), 0.0, h - 1e-6);
      c.track.push_back({u, xy});
    }
    std::sort(c.track.begin() + 1, c.track.end(),
              [](const Observation& a, const Observation& b) { return a.view < b.view; });
  }

  // 3. Assemble the COLMAP model (deterministic order: by reference view, then draw order).
  ColmapModel model;
  model.cameras[1] = {1, "PINHOLE", static_cast<uint64_t>(w), static_cast<uint64_t>(h), {k.fx, k.fy, k.cx, k.cy}};
  for (int v = 0; v < num_views; ++v) {
    ColmapImage img;
    img.image_id = static_cast<uint32_t>(v + 1);
    img.qvec = cameras[v].cam_from_world.QuaternionWxyz();
    img.tvec = cameras[v].cam_from_world.translation;
    img.camera_id = 1;
    img.name = names[v];
    model.images[img.image_id] = img;
  }
  SfmStats st;
  st.candidates = static_cast<int>(cands.size());
  const double sigma_axis = options.sfm_position_noise_m / std::sqrt(3.0);
  uint64_t next_id = 1;
  size_t track_sum = 0;
  for (size_t i = 0; i < cands.size(); ++i) {
    const Candidate& c = cands[i];
    if (static_cast<int>(c.track.size()) < options.sfm_min_track_length) continue;
    const uint64_t hs = Hash(seed, 3, i);
    ColmapPoint3D pt;
    pt.point3D_id = next_id++;
    const Eigen::Vector3d noise(Gaussian(Hash(hs, 1)), Gaussian(Hash(hs, 2)), Gaussian(Hash(hs, 3)));
    pt.xyz = c.point + sigma_axis * noise;
    if (Unit(Hash(hs, 4)) < options.sfm_outlier_fraction) {
      const Eigen::Vector3d dir(Gaussian(Hash(hs, 5)), Gaussian(Hash(hs, 6)), Gaussian(Hash(hs, 7)));
      pt.xyz = c.point + (0.1 + 0.4 * Unit(Hash(hs, 8))) * dir.normalized();
      ++st.outliers;
    }
    const ImageU8& img = images[c.view];
    const int px = std::clamp(static_cast<int>(c.xy.x()), 0, w - 1), py = std::clamp(static_cast<int>(c.xy.y()), 0, h - 1);
    for (int ch = 0; ch < 3; ++ch) pt.rgb[ch] = img.at(px, py, ch);
    double err = 0;
    for (const Observation& o : c.track) {
      ColmapImage& im = model.images.at(static_cast<uint32_t>(o.view + 1));
      pt.track.push_back({im.image_id, static_cast<uint32_t>(im.xys.size())});
      im.xys.push_back(o.xy);
      im.point3D_ids.push_back(static_cast<int64_t>(pt.point3D_id));
      const Eigen::Vector3d proj = cameras[o.view].Project(pt.xyz);
      err += proj.z() > 0 ? (proj.head<2>() - o.xy).norm() : 1e3;
    }
    pt.error = err / c.track.size();
    track_sum += c.track.size();
    ++st.points_per_label[std::min<int>(scene.face_labels[c.face], 3)];
    model.points3D[pt.point3D_id] = std::move(pt);
  }
  st.points = static_cast<int>(model.points3D.size());
  st.mean_track_length = st.points ? static_cast<double>(track_sum) / st.points : 0;
  if (stats) *stats = st;
  return model;
}

}  // namespace atlasgs
