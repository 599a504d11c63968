// `atlasgs synth`: writes a complete AtlasGS-layout dataset with exact ground truth.
//
//   <out>/images/<stem>.png         RGB8 (stem = 6-digit index), anti-aliased
//   <out>/sparse/                   COLMAP model, binary and text (PINHOLE camera 1), points3D.ply
//   <out>/depths/<stem>.npy         float32 (H, W) depth prior (0 = invalid)
//   <out>/normals/<stem>.png        normal prior, rgb = round(255 (1 - n) / 2), n camera-facing
//   <out>/semantics/<stem>.npz      probabilities (H, W, 4) float32, confidence (H, W) float32
//   <out>/gt/mesh.ply               the observable surface (synth/observable.h): triangles, metres,
//                                   vertex colours = albedo (Open3D)
//   <out>/gt/mesh_labels.npy        uint8 (F,) per-face label of gt/mesh.ply (0 wall, 1 floor, 2 ceiling, 3 other)
//   <out>/gt/depth/<stem>.npy       float32 (H, W) z-depth of the pixel-centre ray, 0 = nothing
//   <out>/gt/normal/<stem>.npy      float32 (H, W, 3) camera-frame normal facing the camera, 0 = nothing
//   <out>/gt/semantic/<stem>.png    uint8 labels 0..3, 255 = nothing
//   <out>/gt/structure.txt          "nx ny nz d_f d_c" (n up; floor n.x = d_f, ceiling n.x = d_c)
//   <out>/gt/cameras.json           per frame: name, width, height, fx, fy, cx, cy, cam_from_world (4x4 rows)
//   <out>/gt/scene.json             scene type, seed, prior-noise level and amplitudes, counts; "rendering":
//                                   the realism settings, parameters and per-frame camera (when not default)
#pragma once

#include <array>
#include <filesystem>
#include <string>

#include "atlasgs/synth/options.h"
#include "atlasgs/synth/sfm.h"

namespace atlasgs {

struct SynthSummary {
  int num_views = 0;
  int num_faces = 0;             // rendered triangles
  int num_gt_faces = 0;          // of gt/mesh.ply
  double gt_area = 0, rendered_area = 0;  // m^2
  SfmStats sfm;
  std::array<double, 5> label_fractions{};  // wall, floor, ceiling, other, nothing (over all GT pixels)
  // Wall-clock seconds of the phases (views are processed in parallel, so the per-view phases are
  // summed thread time: render + priors + write can exceed the views' wall time).
  double render_seconds = 0;  // ray casting of all views (GT + anti-aliased RGB, camera model), summed over views
  double prior_seconds = 0;   // simulated priors, summed over views
  double write_seconds = 0;   // per-view image/npy/npz encoding and writing, summed over views
  double views_seconds = 0;   // wall time of the whole per-view phase
  double sfm_seconds = 0;     // simulated SfM (wall)
  double total_seconds = 0;
};

// 6-digit zero-padded stem of view `index`.
std::string SynthStem(int index);

SynthSummary GenerateDataset(const SynthOptions& options, const std::filesystem::path& out_dir);

// A scene a unit test trains on in seconds: 10 views of 80 x 60, seed 3.
SynthOptions SmallSceneOptions(SynthSceneType scene);

}  // namespace atlasgs
