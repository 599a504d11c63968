#include "atlasgs/mesh/extract_mesh.h"

#include <chrono>
#include <cmath>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"

namespace atlasgs {
namespace {
double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Marching cubes, then the reference's cluster filtering (unless post_process is off).
void ExtractAndFilter(const TsdfFusion& fusion, const MeshExtractionOptions& options, MeshExtractionResult* result) {
  auto t0 = std::chrono::steady_clock::now();
  result->fused = fusion.Extract();
  result->fuse_seconds += Since(t0);
  t0 = std::chrono::steady_clock::now();
  result->mesh = options.post_process ? FilterClusters(result->fused, options.clusters, &result->clusters) : result->fused;
  result->post_seconds = Since(t0);
}

}  // namespace

void MeshExtractionOptions::Validate() const {
  // A voxel taken from the run is checked once it is known (ExtractMeshFromRun); the rest now.
  TsdfOptions t = tsdf;
  if (voxel_from_run) t.voxel_size = 1e-9;
  t.Validate();
  clusters.Validate();
  ATLASGS_CHECK(std::isfinite(min_alpha) && min_alpha >= 0 && min_alpha < 1, "mesh: min_alpha must be in [0, 1), got ",
                min_alpha);
}

MeshExtractionResult ExtractMeshFromRun(const std::filesystem::path& run_dir, const MeshExtractionOptions& given,
                                        const MeshProgressCallback& progress) {
  const TrainedRun run = OpenTrainedRun(run_dir, /*load_priors=*/false);
  const Dataset& ds = *run.dataset;
  const Trainer& trainer = *run.trainer;
  MeshExtractionOptions options = given;
  if (options.voxel_from_run) options.tsdf.voxel_size = trainer.options().anchor.voxel_size;
  options.voxel_from_run = false;
  options.Validate();
  const std::vector<int>& views = trainer.train_views();
  ATLASGS_CHECK(!views.empty(), run_dir.string(), ": the run has no training views");

  MeshExtractionResult result;
  result.iteration = trainer.iteration();
  result.tsdf = options.tsdf;
  TsdfFusion fusion(options.tsdf);
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < views.size(); ++i) {
    const Frame& f = ds.frames[views[i]];
    auto t0 = std::chrono::steady_clock::now();
    // Expected depth (depth_ratio = 0 in the reference) and colour of the trained model.
    const ViewMaps m = RenderView(trainer.model().DecodeForView(f.camera), f.camera, trainer.raster_settings());
    const torch::Tensor opaque = m.alpha >= options.min_alpha;
    const torch::Tensor depth = torch::where(opaque, m.depth, torch::zeros_like(m.depth)).to(torch::kFloat32).contiguous();
    const int64_t fused = opaque.sum().item<int64_t>();
    result.pixels_fused += fused;
    result.pixels_below_min_alpha += opaque.numel() - fused;
    const torch::Tensor color = m.color.clamp(0, 1).to(torch::kFloat32).contiguous();
    result.render_seconds += Since(t0);
    t0 = std::chrono::steady_clock::now();
    fusion.Integrate(f.camera, depth.data_ptr<float>(), options.tsdf.use_color ? color.data_ptr<float>() : nullptr);
    result.fuse_seconds += Since(t0);
    ++result.views;
    if (progress) progress(int(i + 1), int(views.size()));
  }
  ExtractAndFilter(fusion, options, &result);
  return result;
}

MeshExtractionResult ExtractMeshFromDepthMaps(const std::filesystem::path& scene, const std::filesystem::path& depth_dir,
                                              bool eval, int llffhold, const MeshExtractionOptions& options,
                                              const MeshProgressCallback& progress) {
  options.Validate();
  ATLASGS_CHECK(std::filesystem::is_directory(depth_dir), depth_dir.string(), ": depth folder not found");
  DatasetOptions dopt;
  dopt.load_images = false;
  dopt.load_priors = false;
  const Dataset ds = LoadDataset(scene, dopt);
  std::vector<int> views, held_out;
  SplitViews(static_cast<int>(ds.frames.size()), eval, llffhold, &views, &held_out);
  ATLASGS_CHECK(!views.empty(), scene.string(), ": no training views");
  MeshExtractionResult result;
  result.tsdf = options.tsdf;
  TsdfFusion fusion(options.tsdf);
  for (size_t i = 0; i < views.size(); ++i) {
    const Frame& f = ds.frames[views[i]];
    const std::filesystem::path path = depth_dir / (f.stem + ".npy");
    ATLASGS_CHECK(std::filesystem::exists(path), path.string(), ": no depth map for frame ", f.name);
    const NpyArray npy = ReadNpy(path);
    const Intrinsics& k = f.camera.intrinsics;
    ATLASGS_CHECK(npy.shape == (std::vector<int64_t>{k.height, k.width}), path.string(), ": expected a ", k.height,
                  " x ", k.width, " depth map (the frame's intrinsics)");
    const std::vector<float> depth = npy.ToFloat();
    auto t0 = std::chrono::steady_clock::now();
    fusion.Integrate(f.camera, depth.data(), nullptr);
    result.fuse_seconds += Since(t0);
    ++result.views;
    if (progress) progress(int(i + 1), int(views.size()));
  }
  ExtractAndFilter(fusion, options, &result);
  return result;
}

}  // namespace atlasgs
