// Structure diagnostics of a trained run (for `atlasgs structure-stats` and the ablation tool): how
// vertical the wall surfels are, how flat and how close to their planes the floor (and ceiling)
// surfels are, against the run's learned structure and, when the scene has one, its ground-truth
// gt/structure.txt (the fair reference when comparing runs); and the expected-depth error against
// gt/depth/<stem>.npy.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace atlasgs {

struct StructureDiagnosticsOptions {
  std::string split = "train";  // views for the depth error
  bool depth = true;
  double min_opacity = 0.05;    // surfels counted in the statistics
};

// JSON: {"run", "iteration", "structure": [raw 5], "stats_vs_learned": {...}, "gt_structure": [5] and
// "stats_vs_gt": {...} if the scene has gt/structure.txt, "depth": {"views", "pixels",
// "mean_abs_error", "median_abs_error"} (m, over GT-valid pixels) if the scene has gt/depth/}.
// Statistics keys: see ToJson(StructureStats) in atlanta/structure_stats.h.
nlohmann::json StructureDiagnostics(const std::filesystem::path& run_dir,
                                    const StructureDiagnosticsOptions& options = {});

}  // namespace atlasgs
