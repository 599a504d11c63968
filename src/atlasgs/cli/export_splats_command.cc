// `atlasgs export-splats <run> -o splats.ply`: the surfels of a run's latest checkpoint as a 3DGS
// Gaussian-splat PLY (layout in report/splat_ply.h and docs/outputs.md).
#include <cstdio>

#include "atlasgs/cli/command.h"
#include "atlasgs/report/splat_ply.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

struct ExportArgs {
  std::string run_dir, output;
  std::vector<double> viewpoint;
  bool full_sh = false;
};

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<ExportArgs>();
  auto* cmd = app.add_subcommand("export-splats", "Write a run's surfels as a Gaussian-splat PLY (3DGS layout, for splat viewers)");
  cmd->add_option("run", a->run_dir, "Run folder written by `atlasgs train`")->required();
  cmd->add_option("-o,--output", a->output, "Output PLY")->required();
  cmd->add_option("--viewpoint", a->viewpoint,
                  "Anchor model: decode colours as seen from this point x y z (default: mean camera centre)")
      ->expected(3);
  cmd->add_flag("--full-sh", a->full_sh, "Write all 45 f_rest coefficients (zeros above the model's SH degree)");
  return [a] {
    SplatExportOptions o;
    if (!a->viewpoint.empty()) o.viewpoint = Eigen::Vector3d(a->viewpoint[0], a->viewpoint[1], a->viewpoint[2]);
    o.pad_sh_to_degree3 = a->full_sh;
    const SplatCloud s = SplatsFromRun(a->run_dir, o);
    WriteSplatPly(a->output, s);
    std::printf("wrote %zu splats (SH degree %d) to %s\n", s.size(), s.sh_degree, a->output.c_str());
    return 0;
  };
}

const CommandRegistration kRegistration{"export-splats", &Setup};

}  // namespace
}  // namespace atlasgs
