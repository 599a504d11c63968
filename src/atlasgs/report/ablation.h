// `atlasgs ablate <scene> -o <dir>`: the paper's ablation rows, each trained, meshed and evaluated in
// its own run folder <dir>/<row>/ (config.json, log.jsonl, checkpoints/, mesh.ply, metrics.json,
// row.json), then ablation.md and ablation.json with CD (cm), F-score, Acc/Comp/NC and wall times, and
// per class (wall, floor, ceiling, other) P/R/F when the scene ships labels for its GT
// (<scene>/gt/mesh_labels.npy: each row's metrics.per_class, a second table in ablation.md).
// Rows (settings applied after the preset and the user's --set values):
//   2dgs        model=2dgs structure.l3d=false structure.l2d=false (explicit 2DGS surfels with the same
//               depth/normal/semantic priors, no Atlanta losses)
//   structured  anchors without the Atlanta losses: structure.l3d=false structure.l2d=false
//   +l3d        structure.l2d=false
//   full        everything on
// Resumable: a row with row.json is skipped (evaluated again from its mesh when it was evaluated under
// another protocol or GT, or without the per-class metrics the labels give); a row whose training was
// interrupted resumes it.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "atlasgs/mesh/extract_mesh.h"
#include "atlasgs/train/training_run.h"

namespace atlasgs {

struct AblationRow {
  std::string name;
  std::vector<std::string> settings;  // key=value, as `train --set`
  std::string description;
};

std::vector<AblationRow> DefaultAblationRows();

struct AblationOptions {
  std::string preset = "fast";
  std::vector<std::string> settings;  // --set for every row
  std::vector<std::string> rows;      // row names to run, in this order (empty: all default rows)
  MeshExtractionOptions mesh;
  std::string protocol;               // empty: from <scene>/gt/scene.json (room -> replica, street -> street)
  std::filesystem::path gt_mesh;      // empty: <scene>/gt/mesh.ply (no GT: rows are trained and meshed only)
  int64_t samples = -1;               // >= 0 overrides the protocol's surface samples
  void Validate() const;
};

struct AblationRowResult {
  std::string name;
  bool skipped = false;               // already finished in an earlier invocation
  nlohmann::json record;              // row.json content
};

struct AblationResult {
  std::vector<AblationRowResult> rows;
  std::filesystem::path markdown, json;
  bool interrupted = false;  // `stop` was set: the row in training stopped at a checkpoint, no tables written
};

// The protocol that suits a scene: `replica` for the synth room (and by default), `street` for the
// synth street (GT cut to what the cameras see: its ground plane spans ~200 m; matrixcity's vertex
// sampling needs a dense scanned GT, which the street's 102 large triangles are not).
std::string ProtocolForScene(const std::filesystem::path& scene);

// `progress` gets every logged training step of the row being trained; when `stop` becomes true
// the row in training writes a checkpoint and RunAblation returns with `interrupted` set.
AblationResult RunAblation(const std::filesystem::path& scene, const std::filesystem::path& out_dir,
                           const AblationOptions& options,
                           const std::function<void(const std::string& row, const StepReport&)>& progress = {},
                           const std::atomic<bool>* stop = nullptr);

// ablation.md content from row records (as RunAblation writes them).
std::string AblationMarkdown(const std::vector<nlohmann::json>& records);

}  // namespace atlasgs
