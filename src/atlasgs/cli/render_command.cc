// `atlasgs render <run> -o <dir>`: images and per-view PSNR of a trained run.
#include <iomanip>
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/train/render_views.h"

namespace atlasgs {
namespace {

struct RenderArgs {
  std::string run_dir, out_dir, split = "train";
};

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  auto* cmd = app.add_subcommand("render", "Render a trained run (RGB, depth, normal, semantics) with per-view PSNR");
  cmd->add_option("run", a->run_dir, "Run folder written by `atlasgs train`")->required();
  cmd->add_option("-o,--output", a->out_dir, "Output folder")->required();
  cmd->add_option("--split", a->split, "train | test")->capture_default_str();
  return [a] {
    const RenderViewsReport r = RenderViews(a->run_dir, a->split, a->out_dir);
    for (const auto& v : r.views)
      std::cout << std::left << std::setw(24) << v.name << std::right << std::fixed << std::setprecision(2)
                << " psnr " << v.psnr << " dB  ssim " << std::setprecision(4) << v.ssim << "\n";
    std::cout << std::fixed << std::setprecision(2) << a->split << ": " << r.views.size() << " views, mean psnr "
              << r.mean_psnr << " dB, mean ssim " << std::setprecision(4) << r.mean_ssim << "; images in "
              << a->out_dir << "\n";
    return 0;
  };
}

const CommandRegistration kRegistration{"render", &Setup};

}  // namespace
}  // namespace atlasgs
