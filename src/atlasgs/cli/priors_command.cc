// `atlasgs priors import <scene> --depth DIR --normal DIR --semantic DIR`: monocular priors in the files
// their tools write, into the scene's layout (see scene/prior_import.h); `atlasgs priors labels <scene>`:
// pseudo-labels from the geometry for a scene without semantic priors (train/geometric_labels.h).
#include <cstdio>

#include "atlasgs/cli/command.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/scene/prior_import.h"
#include "atlasgs/train/geometric_labels.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/strings.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace {

struct PriorArgs {
  std::string scene, depth, normal, semantic, label_map, convention = "atlasgs";
  std::string semantic_format = "labels", coco_ids = "contiguous", coco_mapping = "indoor";
  PriorImportOptions options;
};

struct LabelArgs {
  std::string scene;
  bool overwrite = false;
  GeometricLabelOptions options;
};

// `priors labels`: pseudo-labels from the normal and depth priors (train/geometric_labels.h) into
// semantics/<stem>.png, for a scene without semantic priors.
int WriteGeometricLabels(const LabelArgs& a) {
  namespace fs = std::filesystem;
  const fs::path scene = a.scene, out = scene / "semantics";
  const Dataset ds = LoadDataset(scene);
  ATLASGS_CHECK(ds.layout != DatasetLayout::kMonoSDF, scene.string(),
                ": write labels into an AtlasGS-layout scene (images/, sparse/); a MonoSDF scene has no semantics/");
  int with_normals = 0;
  for (const Frame& f : ds.frames) {
    with_normals += f.HasNormal();
    for (const char* ext : {".png", ".npz"})
      ATLASGS_CHECK(a.overwrite || !fs::exists(out / (f.stem + ext)), (out / (f.stem + ext)).string(),
                    ": exists (pass --overwrite to replace the scene's semantic priors)");
  }
  ATLASGS_CHECK(with_normals > 0, scene.string(), ": no frame has a normal prior (normals/); labels need them");
  std::vector<int> all(ds.frames.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  // Metric depths as the fast preset trains with them (propagation, consensus, smooth maps).
  const DepthAnchoring anchored = AnchorDepthPriors(ds, all, DepthAnchoringOptionsFor(PresetOptions("fast")));
  LogInfo("priors labels: depth anchoring: ", anchored.Summary());
  const GeometricLabels labels = LabelFromGeometry(ds, anchored, a.options);
  CreateFolders(out);
  int written = 0;
  for (size_t v = 0; v < ds.frames.size(); ++v) {
    if (labels.labels[v].empty()) continue;
    const Frame& f = ds.frames[v];
    const int w = f.camera.intrinsics.width, h = f.camera.intrinsics.height;
    fs::remove(out / (f.stem + ".npz"));  // the reader would take an npz first
    WritePng(out / (f.stem + ".png"), ImageU8{w, h, 1, labels.labels[v]});
    ++written;
  }
  std::printf("priors: geometric labels for %d of %zu frames in %s: %s\n", written, ds.frames.size(), out.c_str(),
              labels.Summary().c_str());
  if (written < static_cast<int>(ds.frames.size()))
    LogWarning("priors labels: ", ds.frames.size() - written, " frames have no normal prior and got no labels");
  return 0;
}

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<PriorArgs>();
  CLI::App* priors = app.add_subcommand("priors", "Monocular priors computed elsewhere, into a scene's layout");
  priors->require_subcommand(1);
  CLI::App* imp = priors->add_subcommand(
      "import", "Depth (Depth-Anything-V2 metric .npy, .npy in metres, 16-bit PNG in mm), normals (PNG or .npy) and "
                "label images (a label map, or COCO-panoptic segments) into <scene>/depths, normals, semantics, resized to the images");
  imp->add_option("scene", a->scene, "AtlasGS-layout scene (images/, sparse/)")->required();
  imp->add_option("--depth", a->depth, "Folder of depth maps named by image stem");
  imp->add_option("--depth-scale", a->options.depth_scale,
                  "Metres per stored unit (default: 1 for .npy, 0.001 for 16-bit PNG)");
  imp->add_option("--normal", a->normal, "Folder of normal maps named by image stem");
  imp->add_option("--normal-convention", a->convention,
                  "atlasgs|stablenormal (n = -(2 rgb - 1), the reference's) or omnidata (n = 2 rgb - 1)")
      ->capture_default_str();
  imp->add_option("--semantic", a->semantic,
                  "Folder of label images (<stem>.png, 8 or 16 bit) of a segmenter, or of COCO-panoptic outputs");
  imp->add_option("--semantic-format", a->semantic_format,
                  "labels (with --label-map) or coco-panoptic (<stem>.png of segment ids + <stem>.json segments_info, "
                  "as detectron2 / Mask2Former write them)")
      ->capture_default_str();
  imp->add_option("--label-map", a->label_map,
                  "JSON {\"<label>\": \"wall|floor|ceiling|other|sky|void\", ..., \"default\": \"other\"}");
  imp->add_option("--coco-ids", a->coco_ids,
                  "COCO panoptic category_id: contiguous (detectron2's 0..132) or coco (annotation ids 1..200)")
      ->capture_default_str();
  imp->add_option("--coco-mapping", a->coco_mapping,
                  "indoor (the reference's table, sky to sky) or outdoor (also ground to floor, buildings to wall)")
      ->capture_default_str();
  imp->add_flag("--overwrite", a->options.overwrite, "Replace existing depths/ and normals/ files");
  auto l = std::make_shared<LabelArgs>();
  CLI::App* lab = priors->add_subcommand(
      "labels", "Wall / floor / ceiling / other pseudo-labels from the normal and depth priors and the cameras, into "
                "<scene>/semantics, for a scene without semantic priors");
  lab->add_option("scene", l->scene, "AtlasGS-layout scene with normals/, depths/ and an SfM cloud")->required();
  lab->add_option("--max-angle", l->options.max_angle_deg, "Degrees from horizontal / vertical a surface may tilt")
      ->capture_default_str();
  lab->add_flag("--overwrite", l->overwrite, "Replace existing semantics/ files");
  return [a, l, lab] {
    if (lab->parsed()) return WriteGeometricLabels(*l);
    PriorImportOptions o = a->options;
    o.depth_dir = a->depth;
    o.normal_dir = a->normal;
    o.semantic_dir = a->semantic;
    o.label_map = a->label_map;
    o.semantic_format = ParseSemanticFormat(a->semantic_format);
    o.coco_ids = ParseCocoCategoryIds(a->coco_ids);
    o.coco_mapping = ParseCocoMapping(a->coco_mapping);
    o.normal_convention = ParseNormalConvention(a->convention);
    const PriorImportResult r = ImportPriors(a->scene, o);
    if (!o.depth_dir.empty()) {
      std::printf("priors: %d of %d frames got a depth map in %s/depths\n", r.depth_imported, r.frames, a->scene.c_str());
      if (!r.depth_missing.empty())
        LogWarning("priors: no depth file for ", r.depth_missing.size(), " frames: ", JoinFirst(r.depth_missing, 5));
    }
    if (!o.normal_dir.empty()) {
      std::printf("priors: %d of %d frames got a normal map in %s/normals (%s convention); %.1f %% of the normals "
                  "face the camera\n",
                  r.normal_imported, r.frames, a->scene.c_str(), ToString(o.normal_convention),
                  100 * r.normals_facing_camera);
      if (!r.normal_missing.empty())
        LogWarning("priors: no normal file for ", r.normal_missing.size(), " frames: ", JoinFirst(r.normal_missing, 5));
      if (!r.normal_warning.empty()) LogWarning(r.normal_warning);
    }
    if (!o.semantic_dir.empty()) {
      std::printf("priors: %d of %d frames got labels in %s/semantics", r.semantic_imported, r.frames, a->scene.c_str());
      const char* names[6] = {"wall", "floor", "ceiling", "other", "sky", "void"};
      for (size_t c = 0; c < r.class_shares.size(); ++c)
        std::printf("%s %s %.1f %%", c ? "," : ";", names[c], 100 * r.class_shares[c]);
      std::printf("\n");
      if (!r.semantic_missing.empty())
        LogWarning("priors: no label file for ", r.semantic_missing.size(), " frames: ",
                   JoinFirst(r.semantic_missing, 5));
    }
    return 0;
  };
}

const CommandRegistration kRegistration{"priors", &Setup};

}  // namespace
}  // namespace atlasgs
