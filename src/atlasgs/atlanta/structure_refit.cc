#include "atlasgs/atlanta/structure_refit.h"

#include <algorithm>
#include <cmath>

#include "atlasgs/util/error.h"

namespace atlasgs {

void StructureRefitOptions::Validate() const {
  ransac.Validate();
  ATLASGS_CHECK(min_opacity >= 0 && min_opacity < 1, "structure refit: min_opacity must be in [0, 1)");
  ATLASGS_CHECK(min_floor_surfels >= 3, "structure refit: min_floor_surfels must be >= 3");
  ATLASGS_CHECK(min_ceiling_surfels >= 1, "structure refit: min_ceiling_surfels must be >= 1");
  ATLASGS_CHECK(ceiling_inlier_band > 0, "structure refit: ceiling_inlier_band must be > 0");
  ATLASGS_CHECK(min_floor_inlier_fraction >= 0 && min_floor_inlier_fraction <= 1,
                "structure refit: min_floor_inlier_fraction must be in [0, 1]");
}

namespace {

std::vector<Eigen::Vector3d> Rows(const torch::Tensor& m) {
  const torch::Tensor d = m.to(torch::kFloat64).contiguous();
  const double* p = d.data_ptr<double>();
  std::vector<Eigen::Vector3d> out(d.size(0));
  for (int64_t i = 0; i < d.size(0); ++i) out[i] = Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  return out;
}

}  // namespace

StructureRefit RefitStructure(const torch::Tensor& means, const torch::Tensor& opacities,
                              const torch::Tensor& semantics, const AtlantaStructure& current,
                              const Eigen::Vector3d& center, const StructureRefitOptions& opt) {
  opt.Validate();
  torch::NoGradGuard g;
  StructureRefit r;
  r.structure = current;
  const torch::Tensor keep = opacities.detach().reshape({-1}) > opt.min_opacity;
  const torch::Tensor label = semantics.detach().argmax(1);
  r.surfels = keep.sum().item<int64_t>();
  const std::vector<Eigen::Vector3d> floor = Rows(means.detach().index({keep & (label == kFloor)}));
  const std::vector<Eigen::Vector3d> ceiling = Rows(means.detach().index({keep & (label == kCeiling)}));
  r.floor_surfels = static_cast<int64_t>(floor.size());
  r.ceiling_surfels = static_cast<int64_t>(ceiling.size());

  PlaneFit fit;
  if (opt.keep_floor) {
    fit.ok = true;  // no fit: the current floor stands in for it below
    fit.normal = current.gravity_normal.normalized();
    fit.offset = -current.floor_offset;
    fit.inliers = r.floor_surfels;
  } else if (r.floor_surfels >= opt.min_floor_surfels) {
    fit = FitPlaneRansac(floor, opt.ransac);
  }
  if (!opt.keep_floor && (!fit.ok || fit.inliers < opt.min_floor_surfels)) {
    r.warnings.push_back(StrCat("structure re-fit: ", r.floor_surfels, " floor surfels with opacity > ", opt.min_opacity,
                                fit.ok ? StrCat(" (", fit.inliers, " RANSAC inliers)") : "",
                                ": keeping the current structure"));
    return r;
  }
  Eigen::Vector3d n_fit = fit.normal;
  double d_fit = -fit.offset;
  if (n_fit.dot(center) < d_fit) n_fit = -n_fit, d_fit = -d_fit;  // from the floor towards the cameras
  r.fitted_normal = n_fit;

  const Eigen::Vector3d n = opt.update_full ? n_fit : current.gravity_normal.normalized();
  double d_f = d_fit;
  r.floor_inliers = fit.inliers;
  if (opt.keep_floor) {
    r.floor_kept = true;
    d_f = current.floor_offset;
  } else if (fit.inliers < opt.min_floor_inlier_fraction * r.floor_surfels) {
    r.floor_kept = true;
    r.warnings.push_back(StrCat("structure re-fit: only ", fit.inliers, " of ", r.floor_surfels,
                                " floor surfels fit one plane (< ", opt.min_floor_inlier_fraction,
                                "): keeping the current floor"));
    d_f = current.floor_offset;
  } else if (!opt.update_full) {
    double sum = 0;
    r.floor_inliers = 0;
    for (const auto& p : floor)
      if (std::abs(n_fit.dot(p) - d_fit) < opt.ransac.threshold) sum += n.dot(p), ++r.floor_inliers;
    d_f = sum / std::max<int64_t>(r.floor_inliers, 1);
  }
  if (!r.floor_kept) {
    r.structure.gravity_normal = n;
    r.structure.floor_offset = d_f;
  }

  // Ceiling: median of n . x, then the mean within a band around it; on the cameras' side.
  r.structure.has_ceiling = false;
  r.structure.ceiling_offset = 0;
  const Eigen::Vector3d n_c = r.structure.gravity_normal.normalized();
  const double side = n_c.dot(center) >= d_f ? 1.0 : -1.0;
  if (!current.has_ceiling && r.ceiling_surfels > 0 &&
      r.ceiling_surfels < opt.min_new_ceiling_fraction * r.floor_surfels) {
    // Outdoors, a few sky or facade surfels labelled "ceiling" must not create a ceiling plane (on
    // the synth street 43 of them, against 5387 floor surfels, made one 27 cm above the road).
    r.warnings.push_back(StrCat("structure re-fit: ", r.ceiling_surfels, " ceiling-labelled surfels (< ",
                                opt.min_new_ceiling_fraction, " x the ", r.floor_surfels,
                                " floor surfels) ignored: no ceiling (outdoor mode)"));
  } else if (r.ceiling_surfels >= opt.min_ceiling_surfels) {
    std::vector<double> h;
    for (const auto& p : ceiling) h.push_back(n_c.dot(p));
    std::vector<double> sorted = h;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double med = sorted[sorted.size() / 2];
    double sum = 0;
    for (double v : h)
      if (std::abs(v - med) < opt.ceiling_inlier_band) sum += v, ++r.ceiling_inliers;
    const double d_c = sum / std::max<int64_t>(r.ceiling_inliers, 1);
    // The cameras are between floor and ceiling.
    if (r.ceiling_inliers > 0 && side * (d_c - n_c.dot(center)) > 0) {
      r.structure.ceiling_offset = d_c;
      r.structure.has_ceiling = true;
    } else {
      r.warnings.push_back("structure re-fit: the ceiling surfels do not lie beyond the cameras from the floor: no ceiling");
    }
  } else if (current.has_ceiling) {
    r.warnings.push_back(StrCat("structure re-fit: only ", r.ceiling_surfels, " ceiling surfels: no ceiling (outdoor mode)"));
  }
  r.refitted = true;
  return r;
}

}  // namespace atlasgs
