// Re-fit of the Atlanta structure from the model's own surfels during training (the reference's
// update_structure_prior, atlasgs-reference.md §5), as a pure function of decoded surfel tensors:
// keep surfels with opacity > 0.2, RANSAC on the floor-argmax centres (same budget as the SfM
// estimation), sign rule of EstimateStructure (n points from the floor towards the cameras),
// robust ceiling offset (median band, as EstimateStructure) or no ceiling. Differences from the
// reference, all on purpose:
// - no floor surfels (or RANSAC failing) keeps the current structure with a warning; the reference
//   crashes;
// - with update_full = false the old normal is kept and d_f is the mean of n_old . x over the
//   RANSAC inliers: the reference keeps the old normal but takes d_f fitted with the new one, which
//   is inconsistent by |x_parallel| x (angle between the normals);
// - the ceiling offset is a median-band mean instead of a plain mean, and a ceiling must lie on
//   the cameras' side of the floor and have enough surfels, else outdoor mode (no ceiling).
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "atlasgs/atlanta/plane_ransac.h"
#include "atlasgs/scene/dataset.h"

namespace atlasgs {

struct StructureRefitOptions {
  PlaneRansacOptions ransac;       // 0.05 m, 100 x 1000
  double min_opacity = 0.2;
  int min_floor_surfels = 30;      // fewer -> keep the current structure
  int min_ceiling_surfels = 20;    // fewer -> no ceiling
  // Where the current structure has no ceiling (outdoor mode, or too few SfM ceiling points), the
  // re-fit creates one only from at least this fraction of the floor surfel count. A ceiling must
  // also lie beyond the cameras' centroid from the floor.
  double min_new_ceiling_fraction = 0.1;
  double ceiling_inlier_band = 0.05;
  // A floor fit whose RANSAC inliers are fewer than this fraction of the floor surfels is not trusted:
  // the floor (normal and offset) stays as it is, and only the ceiling is re-fitted. The reference
  // re-fits regardless. Indoors the fraction is ~0.6 (synth room: 7177 of 11623); on the synth street
  // 536 of 5387 scattered road surfels (0.10) moved d_f 30 cm away from a good SfM estimate.
  double min_floor_inlier_fraction = 0.3;
  bool update_full = false;        // replace the normal too (reference: office1, scene0580_00)
  // The floor is known from elsewhere (measured at the start): keep it and re-fit only the ceiling.
  bool keep_floor = false;
  void Validate() const;
};

struct StructureRefit {
  AtlantaStructure structure;      // the result (= current when !refitted)
  bool refitted = false;
  bool floor_kept = false;         // the floor fit was too weak (min_floor_inlier_fraction)
  Eigen::Vector3d fitted_normal = Eigen::Vector3d::Zero();  // RANSAC normal, sign-aligned
  int64_t surfels = 0, floor_surfels = 0, floor_inliers = 0, ceiling_surfels = 0, ceiling_inliers = 0;
  std::vector<std::string> warnings;
};

// means [N,3], opacities [N], semantics [N,4] (argmax = class); camera_center = mean camera centre.
StructureRefit RefitStructure(const torch::Tensor& means, const torch::Tensor& opacities,
                              const torch::Tensor& semantics, const AtlantaStructure& current,
                              const Eigen::Vector3d& camera_center, const StructureRefitOptions& options = {});

}  // namespace atlasgs
