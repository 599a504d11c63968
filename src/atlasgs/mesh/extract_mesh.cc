#include "atlasgs/mesh/extract_mesh.h"

#include <chrono>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {
double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

void MeshExtractionOptions::Validate() const {
  tsdf.Validate();
  clusters.Validate();
}

MeshExtractionResult ExtractMeshFromRun(const std::filesystem::path& run_dir, const MeshExtractionOptions& options,
                                        const MeshProgressCallback& progress) {
  options.Validate();
  const TrainedRun run = OpenTrainedRun(run_dir, /*load_priors=*/false);
  const Dataset& ds = *run.dataset;
  const Trainer& trainer = *run.trainer;
  const std::vector<int>& views = trainer.train_views();
  ATLASGS_CHECK(!views.empty(), run_dir.string(), ": the run has no training views");

  MeshExtractionResult result;
  result.iteration = trainer.iteration();
  TsdfFusion fusion(options.tsdf);
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < views.size(); ++i) {
    const Frame& f = ds.frames[views[i]];
    auto t0 = std::chrono::steady_clock::now();
    // Expected depth (depth_ratio = 0 in the reference) and colour of the trained model.
    const ViewMaps m = RenderView(trainer.model().DecodeForView(f.camera), f.camera, trainer.raster_settings());
    const torch::Tensor depth = m.depth.to(torch::kFloat32).contiguous();
    const torch::Tensor color = m.color.clamp(0, 1).to(torch::kFloat32).contiguous();
    result.render_seconds += Since(t0);
    t0 = std::chrono::steady_clock::now();
    fusion.Integrate(f.camera, depth.data_ptr<float>(), options.tsdf.use_color ? color.data_ptr<float>() : nullptr);
    result.fuse_seconds += Since(t0);
    ++result.views;
    if (progress) progress(int(i + 1), int(views.size()));
  }
  auto t0 = std::chrono::steady_clock::now();
  result.fused = fusion.Extract();
  result.fuse_seconds += Since(t0);
  t0 = std::chrono::steady_clock::now();
  if (options.post_process) {
    result.mesh = FilterClusters(result.fused, options.clusters, &result.clusters);
  } else {
    result.mesh = result.fused;
  }
  result.post_seconds = Since(t0);
  return result;
}

}  // namespace atlasgs
