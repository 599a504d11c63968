// `atlasgs train <scene> -o <run>`: optimise a model on a dataset, with progress and checkpoints.
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/process_memory.h"

namespace atlasgs {
namespace {

struct TrainArgs {
  std::string scene, run_dir, preset = "fast", model, config;
  std::vector<std::string> settings;
  bool resume = false;
  int max_steps = 0;
};

std::string FormatDuration(double s) {
  char buf[32];
  const int t = static_cast<int>(s + 0.5);
  snprintf(buf, sizeof(buf), "%d:%02d:%02d", t / 3600, t / 60 % 60, t % 60);
  return buf;
}

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<TrainArgs>();
  auto* cmd = app.add_subcommand("train", "Train a model on a dataset (AtlasGS, COLMAP or MonoSDF layout)");
  cmd->add_option("scene", a->scene, "Dataset folder")->required();
  cmd->add_option("-o,--output", a->run_dir, "Run folder (config, log, checkpoints)")->required();
  cmd->add_option("--preset", a->preset, "paper | fast | test")->capture_default_str();
  cmd->add_option("--model", a->model, "atlasgs | 2dgs");
  cmd->add_option("--config", a->config, "JSON file of option overrides");
  cmd->add_option("--set", a->settings, "Override one option: key=value (repeatable)");
  cmd->add_flag("--resume", a->resume, "Continue the run in the output folder from its latest checkpoint");
  cmd->add_option("--max-steps", a->max_steps, "Stop (with a checkpoint) after this many iterations");
  return [a] {
    TrainRunOptions run;
    run.scene = a->scene;
    run.run_dir = a->run_dir;
    run.resume = a->resume;
    run.max_steps = a->max_steps;
    run.train = PresetOptions(a->preset);
    if (!a->config.empty()) {
      std::ifstream in(a->config);
      ATLASGS_CHECK(in.good(), a->config, ": cannot open config file");
      nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
      ATLASGS_CHECK(!j.is_discarded(), a->config, ": not valid JSON");
      ApplyJson(run.train, j, a->config);
    }
    if (!a->model.empty()) run.train.model = a->model;
    for (const auto& s : a->settings) ApplySetting(run.train, s);
    if (run.resume && run.scene.empty()) run.scene = LoadRunConfig(run.run_dir).scene;

    const std::atomic<bool>* stop = InterruptFlagOnSignals();
    const bool tty = isatty(STDOUT_FILENO);
    const int total = run.train.iterations;
    auto progress = [&](const StepReport& r, double ips, double eta) {
      char line[256];
      snprintf(line, sizeof(line),
               "it %6d/%d  loss %.4f  psnr %5.2f  surfels %7lld  anchors %7lld  %5.2f it/s  %5.2f GB  eta %s",
               r.iteration, total, r.loss, r.psnr, static_cast<long long>(r.surfels),
               static_cast<long long>(r.anchors), ips, ResidentBytes() / 1e9, FormatDuration(eta).c_str());
      if (tty) std::cout << "\r" << line << "\033[K" << std::flush;
      else std::cout << line << "\n" << std::flush;
    };
    const TrainRunResult res = RunTraining(run, stop, progress);
    if (tty) std::cout << "\n";
    std::cout << (res.stopped_early ? "stopped" : "finished") << " at iteration " << res.final_iteration << " after "
              << FormatDuration(res.seconds) << "; checkpoint in " << (std::filesystem::path(a->run_dir) / "checkpoints")
              << (res.stopped_early ? " (continue with --resume)" : "") << "\n";
    return 0;
  };
}

const CommandRegistration kRegistration{"train", &Setup};

}  // namespace
}  // namespace atlasgs
