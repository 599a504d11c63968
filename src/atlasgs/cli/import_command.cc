// `atlasgs import scannet <scene>.sens -o <scene>` and `atlasgs import scannetpp <scene_dir> -o <scene>`:
// raw dataset captures into the AtlasGS layout (capture/scannet_import.h, capture/scannetpp_import.h).
#include <cstdio>
#include <functional>

#include "atlasgs/capture/scannet_import.h"
#include "atlasgs/capture/scannetpp_import.h"
#include "atlasgs/cli/command.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"

namespace atlasgs {
namespace {

struct ScanNetArgs {
  std::string sens, out, mesh, labels;
  ScanNetImportOptions options;
};

void PrintGt(bool mesh, bool labels, const std::vector<double>& shares, const std::string& out);

// "import: <what> 40 / 120" every `every` items and at the last.
std::function<void(size_t, size_t)> Progress(const char* what, size_t every) {
  return [what, every](size_t done, size_t total) {
    if (done % every == 0 || done == total) std::printf("import: %s %zu / %zu\n", what, done, total), std::fflush(stdout);
  };
}

int RunScanNetImport(const ScanNetArgs& a) {
  ScanNetImportOptions o = a.options;
  o.mesh = a.mesh;
  o.labels = a.labels;
  const ScanNetImportResult r = ImportScanNetSens(a.sens, a.out, o, Progress("frame", 50));
  for (const std::string& w : r.warnings) LogWarning(w);
  std::printf("import: %zu of %zu frames written to %s/images (frame skip %d; %zu frames without a valid pose), %zu points "
              "from the sensor depth in sparse/0%s\n",
              r.frames_written, r.frames_in_file, a.out.c_str(), o.frame_skip, r.frames_invalid_pose, r.points,
              o.sensor_depth_priors ? ", the sensor depth in depths/" : "");
  PrintGt(r.wrote_mesh, r.wrote_labels, r.label_shares, a.out);
  return 0;
}

struct ScanNetppArgs {
  std::string scene, out, images;
  ScanNetppImportOptions options;
};

void PrintGt(bool mesh, bool labels, const std::vector<double>& shares, const std::string& out) {
  if (mesh) std::printf("import: GT mesh in %s/gt/mesh.ply\n", out.c_str());
  if (labels)
    std::printf("import: GT face labels in gt/mesh_labels.npy: wall %.1f %%, floor %.1f %%, ceiling %.1f %%, other %.1f %%\n",
                100 * shares[0], 100 * shares[1], 100 * shares[2], 100 * shares[3]);
  std::printf("import: next: `atlasgs priors import %s --normal DIR --semantic DIR ...`, then `atlasgs train %s`\n",
              out.c_str(), out.c_str());
}

int RunScanNetppImport(const ScanNetppArgs& a) {
  ScanNetppImportOptions o = a.options;
  o.images = a.images;
  const ScanNetppImportResult r = ImportScanNetpp(a.scene, a.out, o, Progress("image", 20));
  for (const std::string& w : r.warnings) LogWarning(w);
  std::printf("import: %zu of %zu %s images written to %s/images (%s; %zu undistorted to pinhole, %zu with a mask "
              "of uncovered pixels), %zu points in sparse/0%s\n",
              r.frames_written, r.images_in_model, o.device.c_str(), a.out.c_str(), r.camera_models.c_str(),
              r.frames_undistorted, r.frames_with_mask, r.points,
              r.depth_written ? StrCat(", ", r.depth_written, " depth maps in depths/").c_str() : "");
  if (r.frames_undistorted)
    std::printf("import: compute the monocular priors on these undistorted images, not on the originals\n");
  PrintGt(r.wrote_mesh, r.wrote_labels, r.label_shares, a.out);
  return 0;
}

CommandRunner Setup(CLI::App& app) {
  CLI::App* imp = app.add_subcommand("import", "Raw dataset captures into the AtlasGS layout (scannet, scannetpp)");
  imp->require_subcommand(1);
  auto s = std::make_shared<ScanNetArgs>();
  CLI::App* sc = imp->add_subcommand(
      "scannet", "A ScanNet <scene>.sens (colour, depth, poses, intrinsics) and optionally its mesh and labels");
  sc->add_option("sens", s->sens, "The capture's .sens file")->required();
  sc->add_option("-o,--output", s->out, "Scene folder to write (images/, sparse/0, depths/, gt/)")->required();
  sc->add_option("--frame-skip", s->options.frame_skip, "Keep every N-th frame (ScanNet records 30 per second)")
      ->capture_default_str();
  sc->add_option("--max-frames", s->options.max_frames, "At most this many frames, evenly spread (0: all kept)")
      ->capture_default_str();
  sc->add_option("--mesh", s->mesh, "The scan's mesh (<scene>_vh_clean_2.ply) -> gt/mesh.ply");
  sc->add_option("--labels", s->labels,
                 "Its NYU40 labels (<scene>_vh_clean_2.labels.ply) -> gt/mesh_labels.npy (wall, floor, ceiling, other)");
  sc->add_flag("--sensor-depth", s->options.sensor_depth_priors,
               "Write the sensor depth as the depth prior (depths/<frame>.npy, metres, at the colour resolution)");
  sc->add_option("--point-voxel", s->options.point_voxel, "Voxel of the point cloud back-projected from the depth (m)")
      ->capture_default_str();
  sc->add_option("--point-stride", s->options.point_stride, "Back-project every N-th depth pixel in x and y")
      ->capture_default_str();
  sc->add_option("--max-depth", s->options.max_depth, "Ignore sensor depths beyond this (m)")->capture_default_str();
  sc->add_flag("--overwrite", s->options.overwrite, "Write into a folder that already holds a scene");
  auto p = std::make_shared<ScanNetppArgs>();
  CLI::App* pp = imp->add_subcommand(
      "scannetpp", "A ScanNet++ scene folder (dslr/ or iphone/ with colmap/, scans/): images undistorted to pinhole");
  pp->add_option("scene", p->scene, "The ScanNet++ scene folder (data/<scene_id>)")->required();
  pp->add_option("-o,--output", p->out, "Scene folder to write (images/, sparse/0, masks/, depths/, gt/)")->required();
  pp->add_option("--device", p->options.device, "dslr or iphone")->capture_default_str();
  pp->add_option("--images", p->images, "Image folder (default: dslr/resized_images or iphone/rgb)");
  pp->add_option("--frame-skip", p->options.frame_skip, "Keep every N-th image (by name)")->capture_default_str();
  pp->add_option("--max-frames", p->options.max_frames, "At most this many images, evenly spread (0: all kept)")
      ->capture_default_str();
  pp->add_flag("--sensor-depth", p->options.sensor_depth_priors,
               "iPhone: its depth maps (iphone/depth/<stem>.png, mm) as the depth prior, undistorted");
  pp->add_flag("--overwrite", p->options.overwrite, "Write into a folder that already holds a scene");
  return [s, p, pp] { return pp->parsed() ? RunScanNetppImport(*p) : RunScanNetImport(*s); };
}

const CommandRegistration kRegistration{"import", &Setup};

}  // namespace
}  // namespace atlasgs
