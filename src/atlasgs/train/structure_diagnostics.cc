#include "atlasgs/train/structure_diagnostics.h"

#include <algorithm>
#include <optional>

#include "atlasgs/atlanta/structure_stats.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/npy.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {
// JSON keys of the classes (SemanticClass order; eval/labels.h has the same, but train precedes eval).
const char* const kClassNames[kNumSemanticClasses] = {"wall", "floor", "ceiling", "other"};

// The q-quantile of sorted values, linearly interpolated between ranks.
double Quantile(const torch::Tensor& sorted, double q) {
  const int64_t n = sorted.numel();
  const double pos = q * double(n - 1);
  const int64_t lo = int64_t(pos), hi = std::min(lo + 1, n - 1);
  const double a = sorted[lo].item<double>(), b = sorted[hi].item<double>();
  return a + (pos - double(lo)) * (b - a);
}

// gt/semantic/<stem>.png as an [H, W] uint8 tensor, checked against the frame's size.
torch::Tensor ReadLabelImage(const fs::path& path, const Frame& f, double resolution) {
  const ImageU8 img = ReadImage(path, 1);
  ATLASGS_CHECK(img.width == f.camera.intrinsics.width && img.height == f.camera.intrinsics.height, path.string(),
                ": GT semantics are ", img.width, "x", img.height, ", the run's view ", f.camera.intrinsics.width, "x",
                f.camera.intrinsics.height, " (resolution factor ", resolution, ")");
  return torch::from_blob(const_cast<uint8_t*>(img.pixels.data()), {img.height, img.width}, torch::kUInt8).clone();
}
}  // namespace

void DepthRatioByClass::Add(const torch::Tensor& rendered, const torch::Tensor& gt, const torch::Tensor& labels) {
  ATLASGS_CHECK(rendered.sizes() == gt.sizes() && gt.sizes() == labels.sizes(), "depth ratio: rendered ",
                rendered.sizes(), ", GT ", gt.sizes(), " and labels ", labels.sizes(), " differ in size");
  const torch::Tensor valid = gt > 0;
  AddValues(rendered / torch::where(valid, gt, torch::ones_like(gt)), valid, labels);
}

void DepthRatioByClass::AddValues(const torch::Tensor& values, const torch::Tensor& valid, const torch::Tensor& labels) {
  const torch::Tensor l = labels.to(torch::kInt64);
  for (int c = 0; c < kNumSemanticClasses; ++c) ratios_[c].push_back(values.masked_select(valid & (l == c)));
}

nlohmann::json DepthRatioByClass::ToJson() const {
  nlohmann::json j = nlohmann::json::object();
  for (int c = 0; c < kNumSemanticClasses; ++c) {
    const torch::Tensor all = ratios_[c].empty() ? torch::empty({0}) : torch::cat(ratios_[c]);
    nlohmann::json& out = j[kClassNames[c]];
    out = {{"pixels", all.numel()}, {"median", nullptr}, {"p10", nullptr}, {"p90", nullptr}};
    if (all.numel() == 0) continue;
    const torch::Tensor sorted = std::get<0>(all.to(torch::kFloat64).sort());
    out["median"] = Quantile(sorted, 0.5);
    out["p10"] = Quantile(sorted, 0.1);
    out["p90"] = Quantile(sorted, 0.9);
  }
  return j;
}

torch::Tensor GravityTilt(const torch::Tensor& normal_cam, const Eigen::Matrix3d& cam_from_world_rotation,
                          const Eigen::Vector3d& up, const torch::Tensor& labels) {
  ATLASGS_CHECK(normal_cam.dim() == 3 && normal_cam.size(2) == 3 && labels.sizes() == normal_cam.sizes().slice(0, 2),
                "gravity tilt: normals ", normal_cam.sizes(), " and labels ", labels.sizes(), " differ in size");
  const Eigen::Vector3d g = cam_from_world_rotation * up.normalized();  // gravity in the camera frame
  const torch::Tensor gc = torch::tensor({g.x(), g.y(), g.z()}, normal_cam.scalar_type());
  const torch::Tensor cosine = torch::matmul(normal_cam, gc).abs();
  const torch::Tensor l = labels.to(torch::kInt64);
  return torch::where((l == kFloor) | (l == kCeiling), 1 - cosine, cosine);
}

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
  // The surfels as training decodes them (colour depends on the viewpoint), for up to kStatViews
  // training views (evenly spaced), with what each contributes to that view's pixels. A surfel seen by
  // several of these views counts once per view.
  constexpr size_t kStatViews = 16;
  const std::vector<int>& train_views = trainer.train_views();
  std::vector<torch::Tensor> means, quats, opacities, semantics, contributions;
  const size_t num_stat_views = std::min(kStatViews, train_views.size());
  for (size_t k = 0; k < num_stat_views; ++k) {
    const int v = train_views[k * train_views.size() / num_stat_views];
    const DecodedSurfels d = trainer.model().DecodeForView(ds.frames[v].camera);
    means.push_back(d.means);
    quats.push_back(d.quats);
    opacities.push_back(d.opacities.reshape({-1}));
    semantics.push_back(d.semantics);
    contributions.push_back(SurfelBlendWeights(d, ds.frames[v].camera, trainer.raster_settings()));
  }
  ATLASGS_CHECK(!means.empty(), run_dir.string(), ": the run has no training views");
  const torch::Tensor all_means = torch::cat(means), all_quats = torch::cat(quats),
                      all_opacities = torch::cat(opacities), all_semantics = torch::cat(semantics),
                      all_contributions = torch::cat(contributions);
  j["surfel_stats_views"] = num_stat_views;
  auto stats = [&](const AtlantaStructure& s) {
    nlohmann::json r = ToJson(ComputeStructureStats(all_means, all_quats, all_opacities, all_semantics, s, opt.min_opacity));
    r["by_contribution"] = ToJson(ComputeStructureStats(all_means, all_quats, all_opacities, all_semantics, s,
                                                        opt.min_opacity, all_contributions));
    return r;
  };
  j["stats_vs_learned"] = stats(trainer.structure().Current());
  const fs::path gt_structure_file = ds.root / "gt" / "structure.txt";
  const std::optional<AtlantaStructure> gt_structure =
      fs::exists(gt_structure_file) ? std::optional<AtlantaStructure>(ReadStructureFile(gt_structure_file)) : std::nullopt;
  if (gt_structure) {
    const AtlantaStructure& gt = *gt_structure;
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
    DepthRatioByClass ratios, target_ratios, normal_tilts;
    int labelled_views = 0, labelled_targets = 0;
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
      const fs::path semantic = ds.root / "gt" / "semantic" / (f.stem + ".png");
      if (fs::exists(semantic)) {
        const torch::Tensor labels = ReadLabelImage(semantic, f, run.train.resolution);
        ratios.Add(m.depth, gt, labels);
        ++labelled_views;
        if (gt_structure)
          normal_tilts.AddValues(
              GravityTilt(m.normal, f.camera.cam_from_world.rotation, gt_structure->gravity_normal, labels),
              m.alpha > 0.5, labels);
        // The metric depth target the run trained this view against (loss.sfm_depth), 0 where invalid.
        const torch::Tensor target = trainer.anchored_depth(v);
        if (target.defined()) {
          target_ratios.Add(target, torch::where(target > 0, gt, torch::zeros_like(gt)), labels);
          ++labelled_targets;
        }
      }
    }
    if (!errors.empty()) {
      const torch::Tensor e = torch::cat(errors).to(torch::kFloat64);
      j["depth"] = {{"split", opt.split},
                    {"views", errors.size()},
                    {"pixels", e.numel()},
                    {"mean_abs_error", e.mean().item<double>()},
                    {"median_abs_error", e.median().item<double>()}};
      if (labelled_views > 0) {
        j["depth"]["ratio_by_class"] = ratios.ToJson();
        j["depth"]["ratio_by_class_views"] = labelled_views;
      }
      if (labelled_views > 0 && gt_structure) j["depth"]["rendered_normal_by_class"] = normal_tilts.ToJson();
      if (labelled_targets > 0) {
        j["depth"]["target_ratio_by_class"] = target_ratios.ToJson();
        j["depth"]["target_ratio_by_class_views"] = labelled_targets;
      }
    }
  }
  return j;
}

}  // namespace atlasgs
