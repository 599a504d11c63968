// `atlasgs report <run> [--scene <dir>] [--eval-json metrics.json]`: a self-contained report.html.
#include <cstdio>

#include "atlasgs/cli/command.h"
#include "atlasgs/report/html_report.h"

namespace atlasgs {
namespace {

struct ReportArgs {
  std::string run_dir, scene, eval_json, mesh, gt, output;
  ReportOptions options;
};

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<ReportArgs>();
  auto* cmd = app.add_subcommand("report", "Write report.html for a run: metrics, curves, views, mesh error");
  cmd->add_option("run", a->run_dir, "Run folder written by `atlasgs train`")->required();
  cmd->add_option("--scene", a->scene, "Dataset folder (default: the run's)");
  cmd->add_option("--eval-json", a->eval_json, "metrics.json of `atlasgs eval` (default: <run>/metrics.json if present)");
  cmd->add_option("--mesh", a->mesh, "Mesh to show (default: <run>/mesh.ply if present)");
  cmd->add_option("--gt", a->gt, "GT mesh for the error colours (default: <scene>/gt/mesh.ply if present)");
  cmd->add_option("-o,--output", a->output, "Output HTML (default: <run>/report.html)");
  cmd->add_option("--views", a->options.num_views, "Views shown side by side")->capture_default_str();
  cmd->add_option("--metric-views", a->options.max_metric_views, "Views rendered for PSNR/SSIM (0 = all)")
      ->capture_default_str();
  cmd->add_option("--mesh-views", a->options.mesh_views, "Training-camera viewpoints of the mesh (plus an overview)")
      ->capture_default_str();
  cmd->add_option("--error-max", a->options.error_max, "Top of the error colour scale, metres")->capture_default_str();
  return [a] {
    ReportOptions o = a->options;
    o.scene = a->scene;
    o.eval_json = a->eval_json;
    o.mesh = a->mesh;
    o.gt_mesh = a->gt;
    o.output = a->output;
    const ReportSummary s = WriteReport(a->run_dir, o);
    std::printf("%s: PSNR %.2f dB, SSIM %.4f over %d %s views; mesh %s, mesh metrics %s; %d images, %.1f s\n",
                s.path.c_str(), s.mean_psnr, s.mean_ssim, s.metric_views, s.split.c_str(),
                s.has_mesh ? (s.has_gt ? "with GT error" : "without GT") : "none", s.has_mesh_metrics ? "yes" : "none",
                s.images, s.seconds);
    return 0;
  };
}

const CommandRegistration kRegistration{"report", &Setup};

}  // namespace
}  // namespace atlasgs
