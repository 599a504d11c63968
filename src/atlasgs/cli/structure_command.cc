// `atlasgs structure <scene>`: estimate the Atlanta structure (gravity, floor, ceiling) from the
// SfM cloud and the semantic priors; --write stores it as sparse/structure_normal.txt.
#include <iomanip>
#include <iostream>

#include "atlasgs/atlanta/structure_estimation.h"
#include "atlasgs/cli/command.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"

namespace atlasgs {
namespace {

struct StructureArgs {
  std::string scene;
  bool write = false;
  double threshold = 0.05;
};

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<StructureArgs>();
  auto* cmd = app.add_subcommand("structure", "Estimate gravity, floor and ceiling planes (Atlanta world)");
  cmd->add_option("scene", a->scene, "Dataset folder")->required();
  cmd->add_flag("--write", a->write, "Write <sparse>/structure_normal.txt (reference format: nx ny nz d_f d_c)");
  cmd->add_option("--threshold", a->threshold, "RANSAC inlier distance (m)")->capture_default_str();
  return [a] {
    const Dataset ds = LoadDataset(a->scene);
    ATLASGS_CHECK(ds.points.size() > 0, a->scene, ": the dataset has no point cloud");
    ATLASGS_CHECK(ds.NumWithSemantics() > 0, a->scene, ": no semantic priors (semantics/<stem>.npz|.png) to label the points");
    StructureEstimationOptions opt;
    opt.ransac.threshold = a->threshold;
    const StructureEstimate e = EstimateStructure(ds, LiftSemantics(ds), opt);
    for (const auto& w : e.warnings) LogWarning(w);
    const auto& s = e.structure;
    std::cout << std::fixed << std::setprecision(6) << "gravity n_g   (" << s.gravity_normal.x() << ", "
              << s.gravity_normal.y() << ", " << s.gravity_normal.z() << ")  [" << e.gravity_source << "]\n"
              << "floor   d_f   " << s.floor_offset << "   (" << e.floor_inliers << " inliers of " << e.floor_points
              << " floor points)\n"
              << "ceiling d_c   " << (s.has_ceiling ? std::to_string(s.ceiling_offset) : std::string("none")) << "   ("
              << e.ceiling_inliers << " of " << e.ceiling_points << " ceiling points within 5 cm of the median)\n"
              << "points        wall " << e.wall_points << ", other " << e.other_points << ", unlabelled "
              << e.unlabelled_points << "\n";
    if (a->write) {
      const auto path = FindSparseModelDir(a->scene) / "structure_normal.txt";
      WriteStructureFile(path, s);
      std::cout << "wrote " << path.string() << "\n";
    }
    return 0;
  };
}

const CommandRegistration kRegistration{"structure", &Setup};

}  // namespace
}  // namespace atlasgs
