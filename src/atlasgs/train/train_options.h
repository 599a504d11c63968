// Everything a training run is configured by. Defaults are the reference's values
// (atlasgs-reference.md §2, §4, §6) for its 40k-iteration schedule; every schedule point is stored
// as a fraction of `iterations`, so shorter presets scale all of them together. Presets (paper,
// fast, test) are JSON overrides of these defaults (train_presets.cc); a config file and
// `--set key=value` apply further overrides with the same keys.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "atlasgs/model/anchor_growth.h"
#include "atlasgs/model/anchor_model.h"
#include "atlasgs/model/surfel_model.h"
#include "atlasgs/scene/point_filter.h"

namespace atlasgs {

// Log-linear decay from `init` to `final` over [start, 1] of the run (get_expon_lr_func).
struct LrSchedule {
  double init = 0, final = 0;
  double start = 0;  // fraction of iterations where the decay starts; lr is 0 before it

  double At(double progress) const;  // progress = iteration / iterations
};

struct LearningRates {
  LrSchedule offset{0.01, 0.0001};  // x camera extent (spatial_lr_scale)
  LrSchedule anchor_feat{0.0075, 0.0075};
  LrSchedule anchor_sem_feat{0.0075, 0.0075};
  LrSchedule scaling{0.007, 0.007};
  LrSchedule mlp_opacity{0.002, 0.00002};
  LrSchedule mlp_cov{0.004, 0.004};
  LrSchedule mlp_color{0.008, 0.00005};
  LrSchedule mlp_sem{0.008, 0.00005};
  // Explicit 2DGS baseline (building-blocks A): position x extent, others constant.
  LrSchedule surfel_position{0.00016, 0.0000016};
  LrSchedule surfel_color{0.0025, 0.0025};
  LrSchedule surfel_opacity{0.05, 0.05};
  LrSchedule surfel_scaling{0.005, 0.005};
  LrSchedule surfel_rotation{0.001, 0.001};
  LrSchedule surfel_semantic{0.0025, 0.0025};
};

struct LossOptions {
  double lambda_dssim = 0.2;
  bool rgb = true;
  bool depth = true;
  double lambda_depth = 0.25, depth_from = 500.0 / 40000, depth_grad_alpha = 0.5;
  int depth_scales = 4;
  bool normal_prior = true;
  // Weight of the prior's term on depth-derived normals relative to its term on rendered normals.
  double normal_prior_surface_weight = 1.0;
  double lambda_normal_prior = 0.1;
  // Reference quirk (§9.7): lambda ramps down linearly from 0.1 to 0 until this point, then jumps
  // back to 0.1. Set normal_prior_ramp_until = 0 for a constant weight.
  double normal_prior_ramp_until = 7000.0 / 40000;
  bool normal_consistency = true;
  double lambda_normal_consistency = 0.05, normal_consistency_from = 7000.0 / 40000;
  // The reference normalises the rendered normal before the term (atlasgs-reference.md §3.2), which
  // only asks the blend to point right: surfels tilted either way cancel and keep their tilt. Stock
  // 2DGS does not, and weights the depth normal by the detached alpha: mean(1 - <sum w n, alpha N>)
  // = mean(sum_i w_i (1 - <n_i, N>) + ...), a pull on every surfel by its blending weight.
  bool normal_consistency_per_surfel = false;
  bool distortion = true;
  double lambda_distortion = 100, distortion_from = 3000.0 / 40000;
  bool semantic = true;
  double lambda_semantic = 1.0, semantic_from = 0;
  // Beyond the reference (sfm_depth.h): the depth prior made metric by a robust per-image affine fit
  // to the SfM points, as an absolute relative-L1 target. Frames with fewer than
  // sfm_depth_min_points usable points are not anchored.
  bool sfm_depth = false;
  double lambda_sfm_depth = 0.2, sfm_depth_from = 0;
  int sfm_depth_min_points = 20;
  // Frames with too few SfM points are anchored from the anchored ones (depth_anchoring.h).
  bool sfm_depth_propagate = false;
  // Rounds of multi-view consensus after anchoring: each frame re-fitted against the others'
  // targets (depth_anchoring.h); with sfm_depth_smooth_map the fit is a smooth affine map of the
  // prior (sfm_depth.h, SmoothAffineMap) instead of one scale and shift.
  int sfm_depth_consensus = 0;
  bool sfm_depth_smooth_map = false;
  // Once the structure is estimated with a measured floor, the anchoring is run again with samples
  // of the floor plane in every frame's fit (FloorPlaneSamples): a plain floor or road that SfM
  // leaves empty or gets metres wrong still gets a metric target.
  bool sfm_depth_floor_plane = false;

  double NormalPriorWeight(double progress) const;
};

struct GrowthSchedule {
  double stats_from = 500.0 / 40000;      // statistics for stats_from < it < until
  double densify_from = 1500.0 / 40000;   // densify when it > densify_from ...
  double densify_until = 20000.0 / 40000; // ... and it < densify_until, every `interval` iterations
  double interval = 100.0 / 40000;
};

// Explicit 2DGS baseline schedule (2DGS train.py, 30k iterations), as fractions of the run.
struct SurfelSchedule {
  double densify_from = 500.0 / 30000, densify_until = 15000.0 / 30000, interval = 100.0 / 30000;
  double opacity_reset_interval = 3000.0 / 30000;
  double sh_degree_interval = 1000.0 / 30000;
};

// Atlanta-world structure prior (atlasgs-reference.md §4.3, §4.4, §5): a learnable [n_raw(3), d_f,
// d_c], re-fitted from the model's surfels at `start`, with the 3D planar loss (it > start) and the
// 2D per-pixel loss (it > l2d_from and it > start). l3d / l2d are the ablation switches.
struct StructureOptions {
  bool enabled = true;
  bool l3d = true;
  bool l2d = true;
  double lambda = 0.1;                    // lambda_struct, both losses
  double lambda_wall_2d = 1.0, lambda_horizontal_2d = 1.0;  // lambda_wall, lambda_floor of L_2D
  double start = 7000.0 / 40000;          // loss_structure_begin
  double l2d_from = 20000.0 / 40000;      // loss_structure_2D_begin
  bool refit = true;                      // update_structure_prior at it == start
  // Beyond the reference: the re-fit replaces only the planes the initial estimate did not measure
  // (a floor without a RANSAC fit to floor points, a missing ceiling): a plane triangulated by SfM is
  // cm-accurate, one fitted to the surfels of a model a few hundred iterations old is not.
  bool refit_only_missing = false;
  // Beyond the reference: a floor or ceiling the SfM cloud has too few points of is estimated from the
  // floor- or ceiling-labelled points of the anchored depth priors (train/depth_anchoring.h).
  bool prior_planes = false;
  // Beyond the reference: a measured floor plane is refined from the training images before training
  // (atlanta/floor_refine.h: offset and tilt swept for the best NCC of floor patches between nearby
  // frames). RANSAC on a realistic capture's SfM or depth-prior points left the realistic street's
  // floor 4-5 cm off, and its road-only evaluation scores that offset at half the F-score.
  bool floor_photometric = false;
  bool update_full = false;               // the re-fit also replaces the normal
  bool learnable = true;                  // false: the planes stay at the SfM estimate (or the re-fit)
  // Beyond the reference: false holds the planes measured at the start (gravity and floor offset by
  // a RANSAC fit to floor points, the ceiling offset by one to ceiling points, SfM or anchored prior
  // points) and learns only the others (a ceiling the re-fit found). L3D's gradient moves a learnable
  // plane to the median of all floor-labelled surfels in the frustum, hidden ones included, away from
  // a cm-accurate SfM estimate (synth street: the floor drifted 23 cm, F 81.1 % learnable against
  // 85.1 % held; docs/results.md).
  bool learn_measured_planes = true;
  // Beyond the reference: the floor and ceiling offsets are not learned by L3D's gradient but set,
  // from the re-fit on and every wall_directions_interval, to the area-weighted median of n_g . x over
  // the rendered floor (ceiling) pixels of up to 16 training views whose rendered normal is within
  // wall_directions_assign_deg of the gravity (atlanta/wall_planes.h, HorizontalPlaneOffset); the
  // gravity stays at its estimate. L3D's gradient moves a learnable plane to the median of all
  // floor-labelled surfels in the frustum, hidden ones behind the surface included (synth street: the
  // floor drifted 23 cm from the SfM's cm-accurate estimate while the road rendered right).
  // Measured (fast preset, one run each): synth street F 83.2 % (learnable 81.1, kept at the SfM
  // estimate 85.1); realistic room 84.5 % (learnable 86.5 / 85.6, kept 85.4). The rendered floor is
  // not the floor plane either: 0.8-3 cm above the GT floor in the room and 12-28 cm off the road on
  // the street, where SfM's RANSAC planes were within 0.5 cm (docs/results.md). Off.
  bool planes_from_render = false;
  double min_opacity_3d = 0.05;           // L_3D uses surfels with radii > 0 and opacity above this
  double min_opacity_refit = 0.2;
  int min_floor_surfels = 30, min_ceiling_surfels = 20;
  // The re-fit keeps the current floor when fewer of the floor surfels than this fraction fit one
  // plane (not in the reference, which re-fits regardless; 0 reproduces it).
  double min_floor_inlier_fraction = 0.3;
  // L3D's per-surfel probability weights without gradient into the semantics (the reference: false).
  // Measured on the synth room (fast preset): the floor/ceiling-labelled surfels no longer collapse
  // (13.9k/8.9k instead of ~1k), but the mislabelled ones among them drag the learnable planes (d_f
  // +27 cm, d_c -74 cm, gravity 4.8 deg off) and F drops 78.0 -> 77.1 %: the reference's gradient
  // into the labels also cleans them. Kept as an ablation switch, off.
  bool detach_probability = false;
  // L3D beyond the reference (atlanta/structure_losses.h, Structure3dOptions): plane_scale > 0 makes
  // the floor/ceiling plane distance a Cauchy M-estimator with that scale (metres) and weights the
  // orientation term by its weight; weight_walls weights the wall term by p_wall.
  double plane_scale = 0;
  bool weight_walls = false;
  LrSchedule lr{0.005, 0.001};            // log-linear from `start` to the end (lr.start is ignored)
  // "True Atlanta" (beyond the reference, off by default): cluster the horizontal wall normals into
  // a few directions at the re-fit and every wall_directions_interval, and pull wall surfel normals
  // to their nearest direction (atlanta/structure_losses.h).
  bool wall_directions = false;
  double lambda_wall_directions = 0.1;
  double wall_directions_interval = 0.05;
  int max_wall_directions = 4;
  double wall_directions_assign_deg = 30;
  // Wall planes (beyond the reference, off by default; atlanta/wall_planes.h): vertical planes found
  // by sequential RANSAC in the rendered wall surface of up to 16 training views, from the re-fit
  // on every wall_directions_interval; wall surfels (wall_planes, 3D: orientation + distance, as the
  // floor term) and rendered wall pixels (wall_planes_2d: relative distance of the expected-depth
  // point) near a plane are pulled onto it.
  // Both weights are multiplied by `lambda`; 2D at 10 x 0.1 = 1 weighs as loss.lambda_sfm_depth's
  // default of the fast preset, whose bends of the depth prior it is there to undo.
  bool wall_planes = false, wall_planes_2d = false;
  double lambda_wall_planes = 1.0, lambda_wall_planes_2d = 10.0;
  double wall_plane_max_distance = 0.15;  // [m] refinement window and largest assignment tolerance
  double wall_plane_min_support = 0.02;   // fraction of the wall area a plane needs
  // The 2D term also takes pixels within the anchored depth targets' relative uncertainty
  // (DepthAnchoring::relative_tolerance x depth) of a plane. Realistic room: F 86.5 -> 84.7 % (walls
  // P/R 96.5/86.5 -> 92.5/83.1): it reaches 10-20 cm and pulls in what is not that wall. Off.
  bool wall_plane_depth_tolerance = false;

  LrSchedule Lr() const { return {lr.init, lr.final, start}; }
  void Validate() const;
};

// The initial cloud beyond the SfM points (depth_anchoring.h; not in the reference).
struct InitCloudOptions {
  // Add points back-projected from the anchored depth priors where the SfM cloud has none, one per
  // cell of the growth's middle level, each confirmed by a second anchored frame.
  bool prior_points = false;
  int prior_stride_px = 8;
  // Leave out SfM points that frames track but every anchored depth fit rejects (far outliers).
  bool drop_depth_outliers = false;
  void Validate() const;
};

// Per-view affine colour transform in the RGB loss (train/exposure.h; not in the reference).
struct ExposureOptions {
  bool enabled = false;
  LrSchedule lr{0.01, 0.001};  // log-linear over the run, 3DGS's exposure schedule
  void Validate() const;
};

// The sky of outdoor captures (train/sky.h; not in the reference).
struct SkyOptions {
  bool enabled = true;      // on when some training frame has sky pixels (given or detected)
  bool detect = true;       // without a sky mask or sky class: depth-prior holes above the horizon
  double lambda = 0.1;      // weight of the mean rendered opacity over sky pixels
  double min_elevation_deg = 1.0;  // detected sky lies at least this far above the horizon
  double min_fraction = 0.002;     // a frame's detected sky smaller than this fraction is dropped
  LrSchedule lr{0.01, 0.001};      // environment colour, log-linear over the run
  void Validate() const;
};

struct TrainOptions {
  std::string preset = "paper";
  std::string model = "atlasgs";  // "atlasgs" (anchors) or "2dgs" (explicit surfels, ablation row 1)
  int iterations = 40000;
  double resolution = 1.0;        // downscale factor applied on load
  // Coarse to fine (not in the reference): iterations up to `coarse_until` (a fraction of the run;
  // 0 = off) train on the views downscaled by a further `coarse_factor` (image, priors, masks and
  // depth targets alike, as `resolution` does), where the rasterizer and the per-pixel losses cost
  // about 1 / coarse_factor^2 of a full-resolution step.
  double coarse_until = 0;
  double coarse_factor = 2;
  uint64_t seed = 0;
  bool eval = false;              // hold out every 8th view (sorted by name), as --eval
  int llffhold = 8;
  std::vector<double> checkpoints = {1500.0 / 40000, 7000.0 / 40000, 20000.0 / 40000, 30000.0 / 40000, 1.0};
  // Also checkpoint every this many minutes of wall time (0 = only at `checkpoints`), keeping the two
  // newest of those besides the scheduled ones, so that a kill loses at most this much work.
  double checkpoint_minutes = 5.0;
  int log_every = 10;             // iterations between progress lines
  int num_threads = 0;            // 0 = all cores
  // A step whose loss or gradients are not finite is skipped (no update); this many in a row stop
  // the run with an error, leaving the last good checkpoint.
  int max_bad_steps = 20;

  // Statistical outlier removal on the SfM cloud before the model is initialised from it (not in the
  // reference; see scene/point_filter.h).
  OutlierFilterOptions init_filter;
  InitCloudOptions init;
  AnchorModelOptions anchor;
  AnchorGrowthOptions growth;
  GrowthSchedule growth_schedule;
  SurfelModelOptions surfels;  // model = 2dgs
  SurfelSchedule surfel_schedule;
  LearningRates lr;
  LossOptions loss;
  StructureOptions structure;
  ExposureOptions exposure;
  SkyOptions sky;
  bool detach_semantics = true;
  // RasterSettings::low_pass_depth: "intersection" (the reference's rasterizer, e0ed020), "centre" or
  // "clamped". Configurations of earlier versions may say low_pass_centre_depth = true / false
  // instead: "centre" / "intersection".
  std::string low_pass_depth = "clamped";

  // Absolute iteration of a fraction of the run (rounded, >= 0).
  int At(double fraction) const;
  void Validate() const;
};

nlohmann::json ToJson(const TrainOptions& options);
// Applies the keys of `overrides` (nested objects or dotted keys); unknown keys are errors that
// name the key and `source`.
void ApplyJson(TrainOptions& options, const nlohmann::json& overrides, const std::string& source);
// "a.b=value": value parsed as JSON if it parses, else as a string.
void ApplySetting(TrainOptions& options, const std::string& assignment);

std::vector<std::string> PresetNames();
// Defaults with the named preset applied.
TrainOptions PresetOptions(const std::string& name);

}  // namespace atlasgs
