// `atlasgs ablate <scene> -o <dir> [--preset fast] [--set k=v ...] [--rows ...]`: the paper's
// ablation rows (report/ablation.h), resumable, with ablation.md / ablation.json.
#include <fstream>
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/report/ablation.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

struct AblateArgs {
  std::string scene, out_dir, gt;
  AblationOptions options;
};

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<AblateArgs>();
  auto* cmd = app.add_subcommand("ablate", "Train, mesh and evaluate the ablation rows (2dgs, structured, +l3d, full)");
  cmd->add_option("scene", a->scene, "Dataset folder")->required();
  cmd->add_option("-o,--output", a->out_dir, "Output folder (one run folder per row)")->required();
  cmd->add_option("--preset", a->options.preset, "paper | fast | test")->capture_default_str();
  cmd->add_option("--set", a->options.settings, "Option override for every row: key=value (repeatable)");
  cmd->add_option("--rows", a->options.rows, "Rows to run (default: all): 2dgs structured +l3d full")->delimiter(',');
  cmd->add_option("--protocol", a->options.protocol, "Evaluation protocol (default: from the scene)");
  cmd->add_option("--gt", a->gt, "GT mesh (default: <scene>/gt/mesh.ply)");
  cmd->add_option("--samples", a->options.samples, "Surface samples per mesh for the metrics (default: the protocol's)");
  a->options.mesh.tsdf.voxel_size = 0;
  cmd->add_option("--voxel", a->options.mesh.tsdf.voxel_size, "TSDF voxel size in metres (0: each row's anchor voxel)")
      ->capture_default_str();
  cmd->add_option("--min-alpha", a->options.mesh.min_alpha,
                  "Do not fuse pixels whose rendered opacity is below this (0: all, as the reference)")
      ->capture_default_str();
  return [a] {
    AblationOptions o = a->options;
    ATLASGS_CHECK(o.mesh.tsdf.voxel_size >= 0, "ablate: --voxel must be >= 0 (0: each row's anchor voxel), got ",
                  o.mesh.tsdf.voxel_size);
    o.mesh.voxel_from_run = o.mesh.tsdf.voxel_size == 0;
    o.gt_mesh = a->gt;
    std::string current;
    const AblationResult r = RunAblation(
        a->scene, a->out_dir, o,
        [&](const std::string& row, const StepReport& s) {
          std::cout << "[" << row << "] it " << s.iteration << " loss " << s.loss << " psnr " << s.psnr << "\n"
                    << std::flush;
        },
        InterruptFlagOnSignals());
    if (r.interrupted) {
      std::cout << "interrupted: the row in training has a checkpoint; run the same command again to resume\n";
      return 130;
    }
    std::ifstream md(r.markdown);
    std::cout << md.rdbuf() << "wrote " << r.markdown.string() << " and " << r.json.string() << "\n";
    return 0;
  };
}

const CommandRegistration kRegistration{"ablate", &Setup};

}  // namespace
}  // namespace atlasgs
