#include "atlasgs/train/render_views.h"


#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/losses.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/colormap.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;

ViewMaps RenderTrainedView(const Trainer& trainer, const Frame& frame) {
  ViewMaps m = RenderView(trainer.model().DecodeForView(frame.camera), frame.camera, trainer.raster_settings());
  m.color = trainer.sky().Composite(m.color, m.alpha, frame.camera);
  return m;
}

RenderViewsReport RenderViews(const fs::path& run_dir, const std::string& split, const fs::path& out_dir) {
  ATLASGS_CHECK(split == "train" || split == "test", "--split must be train or test, got '", split, "'");
  const TrainedRun opened = OpenTrainedRun(run_dir);
  const TrainRunOptions& run = opened.config;
  const Dataset& ds = *opened.dataset;
  const Trainer& trainer = *opened.trainer;
  const std::vector<int>& views = split == "train" ? trainer.train_views() : trainer.test_views();
  ATLASGS_CHECK(!views.empty(), run_dir.string(), ": no ", split, " views (train with --set eval=true to hold out every ",
                run.train.llffhold, "th view)");
  for (const char* d : {"rgb", "depth", "normal", "semantic", "depth_npy", "median_depth_npy", "alpha_npy"}) CreateFolders(out_dir / d);

  torch::NoGradGuard no_grad;
  RenderViewsReport report;
  nlohmann::json per_view = nlohmann::json::array();
  for (size_t i = 0; i < views.size(); ++i) {
    const Frame& f = ds.frames[views[i]];
    const ViewMaps m = RenderTrainedView(trainer, f);
    RenderedView rv;
    rv.name = f.name;
    const torch::Tensor image = f.Image();
    rv.psnr = Psnr(m.color, image);
    rv.psnr_per_channel = PsnrPerChannelMean(m.color, image);
    rv.ssim = Ssim(m.color.clamp(0, 1), image).item<double>();
    WritePng(out_dir / "rgb" / (f.stem + ".png"), RgbToImage(m.color));
    WritePng(out_dir / "depth" / (f.stem + ".png"), DepthToImage(m.depth));
    WritePng(out_dir / "normal" / (f.stem + ".png"), NormalToImage(m.normal));
    WritePng(out_dir / "semantic" / (f.stem + ".png"), SemanticsToImage(m.semantics));
    auto save_map = [&](const char* folder, const torch::Tensor& map) {
      const torch::Tensor t = map.to(torch::kFloat32).contiguous();
      WriteNpy(out_dir / folder / (f.stem + ".npy"), NpyArray::FromFloat({t.size(0), t.size(1)}, t.data_ptr<float>()));
    };
    save_map("depth_npy", m.depth);
    save_map("median_depth_npy", m.median_depth);
    save_map("alpha_npy", m.alpha);
    report.views.push_back(rv);
    report.mean_psnr += rv.psnr / views.size();
    report.mean_ssim += rv.ssim / views.size();
    per_view.push_back({{"name", rv.name}, {"psnr", rv.psnr}, {"psnr_per_channel_mean", rv.psnr_per_channel},
                        {"ssim", rv.ssim}});
    LogDebug("rendered ", i + 1, "/", views.size(), " ", f.name, " psnr ", rv.psnr);
  }
  nlohmann::json j = {{"split", split},         {"iteration", trainer.iteration()}, {"views", per_view},
                      {"mean_psnr", report.mean_psnr}, {"mean_ssim", report.mean_ssim}};
  WriteTextFileDurable(out_dir / "metrics.json", j.dump(2) + "\n");
  return report;
}

}  // namespace atlasgs
