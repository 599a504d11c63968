#include "atlasgs/scene/dataset_readers.h"

#include "atlasgs/scene/frame_priors.h"
#include "atlasgs/util/allocator.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"

namespace atlasgs {
namespace fs = std::filesystem;

void DatasetOptions::Validate() const {
  ATLASGS_CHECK(resolution >= 1.0 && std::isfinite(resolution), "resolution factor must be >= 1, got ", resolution);
  ATLASGS_CHECK(max_depth > 0, "max_depth must be > 0, got ", max_depth);
}

DatasetLayout DetectLayout(const fs::path& root) {
  ATLASGS_CHECK(fs::is_directory(root), root.string(), ": dataset folder not found");
  if (fs::exists(root / "cameras.npz")) return DatasetLayout::kMonoSDF;
  if (fs::is_directory(root / "sparse")) {
    return HasPriorFolders(root) ? DatasetLayout::kAtlasGS : DatasetLayout::kColmap;
  }
  throw Error(StrCat(root.string(), ": unrecognised dataset layout: expected images/ + sparse/ (AtlasGS or COLMAP) "
                     "or cameras.npz + *_rgb.png (MonoSDF)"));
}

namespace {

// Flips prior normals that face away from their pixel's viewing ray. Visible surfaces face the
// camera; a large flipped fraction hints at a wrong sign convention, which is reported.
void OrientNormalsTowardCamera(Frame& f, const fs::path& root) {
  if (!f.HasNormal()) return;
  const torch::Tensor normal = f.Normal();
  const auto& k = f.camera.intrinsics;
  auto xs = (torch::arange(k.width, torch::kFloat32) + 0.5f - static_cast<float>(k.cx)) / static_cast<float>(k.fx);
  auto ys = (torch::arange(k.height, torch::kFloat32) + 0.5f - static_cast<float>(k.cy)) / static_cast<float>(k.fy);
  auto facing = normal.select(2, 0) * xs.unsqueeze(0) + normal.select(2, 1) * ys.unsqueeze(1) + normal.select(2, 2);
  auto away = facing > 0;
  const double fraction = away.to(torch::kFloat32).mean().item<double>();
  if (fraction > 0.5)
    LogWarning(root.string(), ": ", static_cast<int>(fraction * 100), "% of the normal prior of ", f.stem,
               " faces away from the camera; check the normal encoding convention (README)");
  f.SetNormal(torch::where(away.unsqueeze(-1), -normal, normal));
}

}  // namespace

void DownscaleFrame(Frame& f, double factor) {
  Intrinsics& k = f.camera.intrinsics;
  const int w = DownscaledSize(k.width, factor), h = DownscaledSize(k.height, factor);
  if (w == k.width && h == k.height) return;
  k = k.Resized(w, h);
  if (f.HasImage()) f.SetImage(ResizeImage(f.Image(), w, h));
  if (f.HasDepth()) f.SetDepth(ResizeDepth(f.Depth(), w, h));
  if (f.HasNormal()) f.SetNormal(ResizeNormals(f.Normal(), w, h));
  if (f.HasSemantics())
    f.SetSemantics(ResizeProbabilities(f.SemanticProb(), w, h),
                   ResizeImage(f.SemanticConf().unsqueeze(-1), w, h).squeeze(-1));
  if (f.HasMask()) f.SetMask(ResizeMask(f.Mask(), w, h));
  if (f.HasSky()) f.SetSky(ResizeMask(f.Sky(), w, h));
  if (f.HasDepthFar()) f.SetDepthFar(ResizeMask(f.DepthFar(), w, h));
}

Dataset LoadDataset(const fs::path& root, const DatasetOptions& options) {
  options.Validate();
  const DatasetLayout layout = DetectLayout(root);
  Dataset ds = layout == DatasetLayout::kMonoSDF ? LoadMonoSDFDataset(root, options) : LoadAtlasGSDataset(root, options);
  ds.metadata["resolution_factor"] = options.resolution;
  std::vector<std::exception_ptr> errors(ds.frames.size());
#pragma omp parallel for schedule(dynamic)
  for (size_t i = 0; i < ds.frames.size(); ++i) {
    try {
      OrientNormalsTowardCamera(ds.frames[i], root);
      DownscaleFrame(ds.frames[i], options.resolution);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  // Loading frees each frame's float32 maps between the frames' compact ones (2.4 GB retained at
  // 1,000 frames of 640x480): returned to the system before the caller's work adds its own.
  ReleaseFreeHeapMemory();
  return ds;
}

}  // namespace atlasgs
