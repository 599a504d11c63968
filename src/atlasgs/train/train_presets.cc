// Presets are data: JSON overrides of the reference defaults in train_options.h. Schedules are
// fractions of `iterations`, so changing the iteration count keeps every preset consistent.
// fast: the 2DGS baseline densifies every 60 iterations instead of the scaled 8. Its statistic is a
// mean over the views seen since the last step, and 8 views make that mean so noisy that the
// surfel count exploded (32k -> 776k by iteration 200, 0.85 it/s). Opacity resets are off: with
// the scaled schedule (reset every 300, prune 60 later) the reset surfels could not recover above
// the 0.05 prune threshold in time and the model collapsed (94k surfels at it 300 -> 30 at it 400).
// fast: the normal prior acts on rendered normals only (loss.normal_prior_surface_weight 0). On
// the depth-derived normals it pulls every plain surface of the synth room towards the camera: the
// smoothest expected-depth map makes the front of each surfel layer opaque. Median rendered/GT
// depth on the 8 test views at iteration 500 (wall, floor, ceiling, other): 0.900/0.927/0.871/0.971
// with the term, 0.946/0.947/0.910/0.981 without it, 0.959/0.953/0.925/0.988 with no normal prior
// at all; exact (noise-free) priors with the term: 0.909/0.933/0.888/0.977, so prior noise is not
// the cause. The reference's 40k iterations have time to undo it; 3000 do not. Normal consistency
// still ties the depth normals to the rendered ones.
// fast: loss.sfm_depth on (not in the reference; sfm_depth.h). The scale-invariant depth loss
// leaves plain walls free to drift along the rays; the SfM-anchored target holds them. Synth room,
// 320x240, eval split, 3000 iterations: median rendered/GT depth on the test views at it 500
// 0.989/0.980/0.980/0.998 (0.946/0.947/0.910/0.981 without); mesh (replica protocol) F 77.9 %,
// Acc 2.73 cm, Comp 7.30 cm, where the same run without it had F 30.2 %, Acc 7.92, Comp 11.88.
// fast: loss.lambda_sfm_depth 1.0, not 0.2. The scale-invariant loss is an MSE in metres of prior
// depth, so its pull grows with the square of the scene's size while the relative L1 of the anchored
// term does not: on the synth street at 0.2 the road of every ground-level view ended a nearly
// constant ~3 m short (median rendered/GT road depth 0.64-0.76 on the 5 ground-level test views at
// it 525; the scale-invariant loss does not see a shift that the road's pixels share). At 1.0:
// 0.92-0.99 at it 525 (facades 0.99-1.00). With the distortion loss off instead: 0.52-0.62, so it is
// not the cause. Synth room (1 thread, observable GT, replica): F 92.4 %, Acc 1.96 cm at 1.0,
// against 89.1 %, Acc 2.38 cm at 0.2.
// fast: the depth priors reach what the SfM cloud misses (depth_anchoring.h, structure_prior.h; none
// in the reference): loss.sfm_depth_propagate anchors the frames with too few SfM points from the
// anchored ones, init.prior_points seeds anchors on surfaces without SfM points, init.drop_depth_outliers
// leaves out the far SfM outliers, structure.prior_planes fits a floor or ceiling the SfM cloud lacks
// to the labelled prior points, structure.refit_only_missing keeps the planes measured at the start
// through the re-fit. Each acts where the SfM cloud is short (on the clean room the prior points
// still fill the 8 cm cells without an SfM point: 21k beside 43k SfM points). Realistic 80-view room (synth
// --realism high: 1751 COLMAP points, 4 on the ceiling, 45 of 70 frames with >= 20 points), 384x288,
// eval split, 1 thread, replica protocol: F 70.0 -> 82.8 % (P 76.4 -> 91.0, R 64.6 -> 75.9; ceiling
// P/R 68.1/67.9 -> 97.4/94.8, walls 71.8/63.3 -> 88.6/79.1; test PSNR 23.9 -> 25.6 dB); the fused GT
// depth of its training views scores 90.9 %. Clean 80-view room (synth --views 80 --width 384
// --height 288): F 91.1 -> 94.1 % (walls P/R 94.2/89.6 -> 95.7/92.2; fused GT depth 95.6 %).
// fast: wall planes (structure.wall_planes, structure.wall_planes_2d; atlanta/wall_planes.h, not in
// the reference). With the options above the realistic room's remaining error was on the walls:
// 13 % of the wall pixels of the training views more than 5 cm off (mean -2.3 cm, towards the
// cameras; up to -5 cm in a run of close-up views that propagation anchored), walls P/R 89.5/79.9.
// Same room and protocol: F 83.4 -> 86.5 % (P 91.8 -> 95.4, R 76.4 -> 79.2; walls 89.5/79.9 ->
// 96.5/86.5; test PSNR 25.5 -> 25.8 dB); the 2D term alone 86.1 %. Planes clustered from the decoded
// surfels instead of the rendered surface scored 74.8 %: the anchors decode surfels around and
// behind the surface, so every plane's tolerance sat at its 15 cm cap and the planes jumped between
// clusterings.
// fast: multi-view consensus of the depth targets (loss.sfm_depth_consensus 2, loss.sfm_depth_smooth_map;
// depth_anchoring.h, not in the reference). Each frame's metric target extrapolates its SfM fit to the
// plain walls, and one scale and shift per image cannot undo the prior's low-frequency error, so the
// targets of one wall disagree by a few per cent between frames and the rendered walls sat in front
// of the GT (realistic room: training-view wall targets p10/median/p90 of target / GT depth
// 0.945/0.988/1.028, rendered walls 0.956/0.989/1.003). Two rounds fitting every frame's smooth affine
// map to the other frames' targets: targets 0.970/0.993/1.013; F 84.7 -> 87.1 % (walls P/R 93.4/83.5
// -> 96.6/86.9, Acc 2.48 -> 1.96 cm, test PSNR 25.4 -> 25.9 dB; a second run 87.9 %); clean room
// 95.05 -> 95.44 % (walls 98.5/94.6 -> 99.4/95.7); synth street 85.10 -> 85.17 % (every frame there
// has its SfM points; test PSNR 27.1 -> 28.3 dB; docs/results.md).
// fast: the anchoring again with samples of the measured floor plane (loss.sfm_depth_floor_plane, not in
// the reference): on a road or plain floor that COLMAP leaves empty or metres wrong, the frames' fits
// had only the facades' points and extrapolated the prior's error onto the ground (realistic street:
// floor targets / GT p10 0.89 -> 0.98; F 33.0 -> 87.2 %; realistic room 87.8 -> 89.1 %; docs/results.md).
// fast: the measured floor refined from the images (structure.floor_photometric, not in the reference):
// the realistic street's COLMAP and prior floors were 5 and 4 cm off (docs/results.md).
// fast: the structure terms (re-fit, L3D, wall planes) start at 35 % of the run, not at the reference's
// 7000/40000 = 17.5 %. At 17.5 % of 3000 iterations (it 525) a realistic capture's model is still a fog
// of faint surfels (realistic street: 147 of ~70k decoded surfels above opacity 0.1, none above 0.2; the
// re-fit found 0 floor surfels), and L3D stood the wall-labelled ones up into sheets in front of the
// facades (`+l3d` row: mesh vertices up to 4 m above the road, F 37.5 %). Reference's 7000 iterations
// leave its model formed. One run each, 1 thread (docs/results.md): realistic street full 80.9 -> 86.1 %,
// `+l3d` 37.5 -> 85.4 % (structured 84.4: the ablation is monotone); clean street 84.2 -> 84.9 %; clean
// room 93.5 -> 95.5 %; realistic room 88.5 (2 threads) -> 87.5 %.
// fast: the anchor features, the anchors' scaling and the covariance MLP (rotations and scales) decay
// 10x to the end of the run; the reference keeps them constant (Scaffold-GS's values) while its
// offsets and the other MLPs decay 100x. In the last steps of a run only they still move, at full
// step: the realistic room's collapse was a runaway of its floor and ceiling surfels in the last ~20
// of 3000 steps (rendered floor normals 0.010 -> 0.331 from the gravity; docs/results.md). One run
// each, 1 thread: realistic room seed 0 F 82.8 -> 88.0 %, test PSNR 24.2 -> 26.2 dB; seed 1 87.1 ->
// 88.1 %, 25.6 -> 26.1 dB; clean demo room seed 0 94.9 -> 95.7 %, 34.1 -> 36.5 dB; seed 2 95.3 ->
// 95.8 %, 34.0 -> 36.7 dB; clean street (2 threads) 87.4 -> 89.4 %, 27.8 -> 28.7 dB; realistic street
// seed 0 81.9 -> 80.7 %, 25.3 -> 25.3 dB (rendered normals worse: road 0.125 -> 0.213, facades 0.023
// -> 0.083), seed 1 83.7 -> 87.5 %, 24.8 -> 25.4 dB (road 0.196 -> 0.182, facades 0.058 -> 0.028).
// fast: the normal prior's weight stays at 0.1 from the first step (loss.normal_prior_ramp_until 0).
// The reference ramps it down from 0.1 to 0 over its first 17.5 % and then jumps back to 0.1
// (atlasgs-reference.md §9.7 flags it as likely unintended), so the surfels' orientations form
// without it. One run each, 1 thread: realistic street seeds 0/1/2 F 80.7/87.5/89.1 -> 88.2/88.7/87.8 %
// (mean 85.8 -> 88.2, range 8.3 -> 0.9 points; test PSNR -0.5/-0.7/-0.5 dB); realistic room seeds 0/1
// 88.0/88.1 -> 88.3/88.0 %; demo room 95.7 -> 95.8 % (PSNR 36.5 -> 36.2 dB); clean street 88.7 %
// (89.4 % with the ramp, 2 threads; its `structured` and `+l3d` rows 88.8 and 89.0 % on 1 thread).
// fast: coarse to fine (coarse_until 0.3, not in the reference): the first 30 % of the run trains on
// views at half size, ending before the structure terms (35 %) so that their re-fit and losses see
// full-resolution views. Such a step costs about half a full one; training 9-17 % shorter. One run
// each, 1 thread, side by side with the same binary without it (docs/results.md): demo room seeds
// 0/1 F 95.75/95.77 -> 95.79/95.80 %, test PSNR 39.80/39.79 -> 39.33/39.70 dB; realistic room seeds
// 0/1 88.76/88.80 -> 88.92/88.82 %, 26.79/26.75 -> 26.82/26.73 dB; clean street 89.66 -> 89.76 %,
// 29.65 -> 29.51 dB; realistic street 89.91 -> 89.61 %, 25.65 -> 25.56 dB.
// test: no anchor budget (growth.max_anchors 0): its scenes are tiny (64 x 48 images), where one
// anchor per 64 training pixels is fewer than the initial anchors and would stop all growth.
#include <map>

#include "atlasgs/train/train_options.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

const char* const kPresets = R"json({
  "paper": {},
  "fast": {
    "iterations": 3000,
    "coarse_until": 0.3,
    "anchor": {"voxel_size": 0.02},
    "loss": {"normal_prior_surface_weight": 0.0, "normal_prior_ramp_until": 0.0, "sfm_depth": true, "lambda_sfm_depth": 1.0,
             "sfm_depth_propagate": true, "sfm_depth_consensus": 2, "sfm_depth_smooth_map": true,
             "sfm_depth_floor_plane": true},
    "init": {"prior_points": true, "drop_depth_outliers": true},
    "structure": {"start": 0.35, "prior_planes": true, "floor_photometric": true, "refit_only_missing": true, "learn_measured_planes": false, "wall_planes": true,
                  "wall_planes_2d": true},
    "2dgs": {"interval": 0.02, "opacity_reset_interval": 1.0},
    "lr": {"anchor_feat": {"final": 0.00075}, "anchor_sem_feat": {"final": 0.00075}, "scaling": {"final": 0.0007},
           "mlp_cov": {"final": 0.0004}},
    "log_every": 25
  },
  "test": {
    "iterations": 120,
    "anchor": {"voxel_size": 0.05, "num_offsets": 5},
    "growth": {"interval": 0.05, "max_anchors": 0},
    "2dgs": {"interval": 0.05, "opacity_reset_interval": 1.0},
    "checkpoints": [0.5, 1.0],
    "log_every": 20
  }
})json";

const nlohmann::json& Presets() {
  static const nlohmann::json presets = nlohmann::json::parse(kPresets);
  return presets;
}

}  // namespace

std::vector<std::string> PresetNames() {
  std::vector<std::string> names;
  for (const auto& [name, value] : Presets().items()) names.push_back(name);
  return names;
}

TrainOptions PresetOptions(const std::string& name) {
  ATLASGS_CHECK(Presets().contains(name), "unknown preset '", name, "' (choose paper, fast or test)");
  TrainOptions options;
  ApplyJson(options, Presets().at(name), "preset " + name);
  options.preset = name;
  return options;
}

}  // namespace atlasgs
