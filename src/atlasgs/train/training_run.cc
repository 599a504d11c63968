#include "atlasgs/train/training_run.h"

#include <chrono>
#include <fstream>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

void WriteTextAtomic(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    ATLASGS_CHECK(out.good(), tmp.string(), ": cannot write");
    out << text;
  }
  fs::rename(tmp, path);
}

std::string CheckpointName(int iteration) {
  char buf[32];
  snprintf(buf, sizeof(buf), "ckpt_%06d.pt", iteration);
  return buf;
}

nlohmann::json ReportJson(const StepReport& r, double seconds) {
  nlohmann::json j = {{"iteration", r.iteration}, {"view", r.view},         {"loss", r.loss},
                      {"psnr", r.psnr},           {"surfels", r.surfels},   {"anchors", r.anchors},
                      {"time", seconds},          {"densified", r.densified}};
  j["terms"] = r.terms;
  if (!r.structure.empty()) j["structure"] = r.structure;
  j["timings_ms"] = {{"decode", 1e3 * r.timings.decode},       {"render_forward", 1e3 * r.timings.render},
                     {"losses", 1e3 * r.timings.losses},       {"backward", 1e3 * r.timings.backward},
                     {"densify", 1e3 * r.timings.densify},     {"optimizer", 1e3 * r.timings.optimizer}};
  return j;
}

}  // namespace

fs::path LatestCheckpoint(const fs::path& run_dir) {
  const fs::path latest = run_dir / "checkpoints" / "latest";
  ATLASGS_CHECK(fs::exists(latest), latest.string(), ": no checkpoint in this run folder");
  std::ifstream in(latest);
  std::string name;
  in >> name;
  const fs::path path = run_dir / "checkpoints" / name;
  ATLASGS_CHECK(fs::exists(path), latest.string(), ": names ", name, " which does not exist");
  return path;
}

TrainedRun OpenTrainedRun(const fs::path& run_dir, bool load_priors, const fs::path& scene) {
  TrainedRun run;
  run.config = LoadRunConfig(run_dir);
  if (!scene.empty()) run.config.scene = scene;
  ATLASGS_CHECK(fs::exists(run.config.scene), run.config.scene.string(), ": scene folder of run ", run_dir.string(),
                " not found");
  DatasetOptions dopt;
  dopt.resolution = run.config.train.resolution;
  dopt.load_priors = load_priors;
  run.dataset = std::make_unique<Dataset>(LoadDataset(run.config.scene, dopt));
  run.trainer = std::make_unique<Trainer>(run.config.train, *run.dataset);
  run.trainer->LoadCheckpoint(LatestCheckpoint(run_dir));
  return run;
}

TrainRunOptions LoadRunConfig(const fs::path& run_dir) {
  const fs::path path = run_dir / "config.json";
  std::ifstream in(path);
  ATLASGS_CHECK(in.good(), path.string(), ": not a run folder (config.json missing)");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ATLASGS_CHECK(!j.is_discarded() && j.contains("scene") && j.contains("options"), path.string(),
                ": malformed run configuration");
  TrainRunOptions o;
  o.scene = j["scene"].get<std::string>();
  o.run_dir = run_dir;
  ApplyJson(o.train, j["options"], path.string());
  return o;
}

TrainRunResult RunTraining(const TrainRunOptions& options, const std::atomic<bool>* stop,
                           const ProgressCallback& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  TrainOptions train = options.train;
  const fs::path ckpt_dir = options.run_dir / "checkpoints";
  if (options.resume) {
    // The run's own configuration wins: a resumed run must be the same run.
    const TrainRunOptions saved = LoadRunConfig(options.run_dir);
    train = saved.train;
  } else {
    ATLASGS_CHECK(!fs::exists(ckpt_dir / "latest"), options.run_dir.string(),
                  ": already holds a run; pass --resume to continue it or choose another folder");
  }
  train.Validate();
  fs::create_directories(ckpt_dir);

  DatasetOptions dopt;
  dopt.resolution = train.resolution;
  LogInfo("loading ", options.scene.string(), " (resolution factor ", train.resolution, ")");
  const Dataset dataset = LoadDataset(options.scene, dopt);
  Trainer trainer(train, dataset);
  if (options.resume) {
    const fs::path ckpt = LatestCheckpoint(options.run_dir);
    trainer.LoadCheckpoint(ckpt);
    LogInfo("resumed from ", ckpt.string(), " at iteration ", trainer.iteration());
  } else {
    trainer.Initialize();
    nlohmann::json cfg = {{"scene", fs::absolute(options.scene).string()}, {"options", ToJson(train)}};
    WriteTextAtomic(options.run_dir / "config.json", cfg.dump(2) + "\n");
    LogInfo(dataset.frames.size(), " frames (", trainer.train_views().size(), " train, ", trainer.test_views().size(),
            " test), ", dataset.points.size(), " points -> ", trainer.model().NumPrimitives(), " anchors");
  }
  for (const auto& line : trainer.DescribeLossTerms()) LogInfo("loss ", line);

  std::ofstream log(options.run_dir / "log.jsonl", std::ios::app);
  std::vector<int> checkpoint_its;
  for (double f : train.checkpoints) checkpoint_its.push_back(train.At(f));
  int saved_at = -1;
  auto save = [&] {
    saved_at = trainer.iteration();
    const std::string name = CheckpointName(trainer.iteration());
    trainer.SaveCheckpoint(ckpt_dir / name);
    WriteTextAtomic(ckpt_dir / "latest", name + "\n");
    WriteRawStructure(options.run_dir / "structure.txt", trainer.structure().Raw());
  };

  TrainRunResult result;
  const int start_it = trainer.iteration();
  const auto t_loop = std::chrono::steady_clock::now();
  int steps = 0;
  while (!trainer.Done()) {
    if ((stop && stop->load()) || (options.max_steps > 0 && steps >= options.max_steps)) {
      result.stopped_early = true;
      break;
    }
    const StepReport rep = trainer.Step();
    ++steps;
    result.last_psnr = rep.psnr;
    result.surfels = rep.surfels;
    const bool last = trainer.Done();
    if (rep.iteration % train.log_every == 0 || last || rep.iteration == 1 || !rep.structure.empty()) {
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_loop).count();
      const double ips = (trainer.iteration() - start_it) / std::max(elapsed, 1e-9);
      const double eta = (train.iterations - trainer.iteration()) / std::max(ips, 1e-9);
      log << ReportJson(rep, elapsed).dump() << "\n";
      log.flush();
      if (progress) progress(rep, ips, eta);
    }
    if (std::find(checkpoint_its.begin(), checkpoint_its.end(), rep.iteration) != checkpoint_its.end()) save();
  }
  if (saved_at != trainer.iteration() && trainer.iteration() > start_it) save();
  result.final_iteration = trainer.iteration();
  result.anchors = trainer.model().NumPrimitives();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return result;
}

}  // namespace atlasgs
