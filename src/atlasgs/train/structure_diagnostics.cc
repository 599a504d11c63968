#include "atlasgs/train/structure_diagnostics.h"

#include "atlasgs/atlanta/structure_stats.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/npy.h"

namespace atlasgs {
namespace fs = std::filesystem;

nlohmann::json StructureDiagnostics(const fs::path& run_dir, const StructureDiagnosticsOptions& opt) {
  ATLASGS_CHECK(opt.split == "train" || opt.split == "test", "split must be train or test, got '", opt.split, "'");
  const TrainedRun opened = OpenTrainedRun(run_dir);
  const TrainRunOptions& run = opened.config;
  const Dataset& ds = *opened.dataset;
  const Trainer& trainer = *opened.trainer;
  torch::NoGradGuard no_grad;

  nlohmann::json j = {{"run", run_dir.string()}, {"iteration", trainer.iteration()}, {"model", run.train.model}};
  const auto raw = trainer.structure().Raw();
  j["structure"] = std::vector<double>(raw.begin(), raw.end());
  const DecodedSurfels all = trainer.model().DecodeAll();
  auto stats = [&](const AtlantaStructure& s) {
    return ToJson(ComputeStructureStats(all.means, all.quats, all.opacities, all.semantics, s, opt.min_opacity));
  };
  j["stats_vs_learned"] = stats(trainer.structure().Current());
  const fs::path gt_structure = ds.root / "gt" / "structure.txt";
  if (fs::exists(gt_structure)) {
    const AtlantaStructure gt = ReadStructureFile(gt_structure);
    j["gt_structure"] = {gt.gravity_normal.x(), gt.gravity_normal.y(), gt.gravity_normal.z(), gt.floor_offset,
                         gt.has_ceiling ? gt.ceiling_offset : 0.0};
    j["stats_vs_gt"] = stats(gt);
    const double c = std::abs(gt.gravity_normal.dot(trainer.structure().Current().gravity_normal));
    j["gravity_error_deg"] = std::acos(std::min(1.0, c)) * 180 / M_PI;
  }

  const fs::path gt_depth = ds.root / "gt" / "depth";
  if (opt.depth && fs::exists(gt_depth)) {
    const std::vector<int>& views = opt.split == "train" ? trainer.train_views() : trainer.test_views();
    std::vector<torch::Tensor> errors;
    for (int v : views) {
      const Frame& f = ds.frames[v];
      const fs::path path = gt_depth / (f.stem + ".npy");
      if (!fs::exists(path)) continue;
      const NpyArray arr = ReadNpy(path);
      std::vector<float> values = arr.ToFloat();
      ATLASGS_CHECK(arr.shape.size() == 2 && arr.shape[0] == f.camera.intrinsics.height &&
                        arr.shape[1] == f.camera.intrinsics.width,
                    path.string(), ": GT depth does not match the run's resolution (resolution factor ",
                    run.train.resolution, ")");
      const torch::Tensor gt = torch::from_blob(values.data(), {arr.shape[0], arr.shape[1]}).clone();
      const ViewMaps m = RenderView(trainer.model().DecodeForView(f.camera), f.camera, trainer.raster_settings());
      errors.push_back((m.depth - gt).abs().masked_select(gt > 0));
    }
    if (!errors.empty()) {
      const torch::Tensor e = torch::cat(errors).to(torch::kFloat64);
      j["depth"] = {{"split", opt.split},
                    {"views", errors.size()},
                    {"pixels", e.numel()},
                    {"mean_abs_error", e.mean().item<double>()},
                    {"median_abs_error", e.median().item<double>()}};
    }
  }
  return j;
}

}  // namespace atlasgs
