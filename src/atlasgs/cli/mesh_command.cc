// `atlasgs mesh <run> -o mesh.ply`: TSDF mesh of a trained run (atlasgs-reference.md §7).
// `atlasgs mesh --depth-dir D --scene S -o mesh.ply`: the same fusion of given depth maps (e.g. a
// synth scene's gt/depth: the best these views can give under the evaluation protocol).
#include <algorithm>
#include <cstdio>
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/mesh/extract_mesh.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

struct MeshArgs {
  std::string run_dir, output, raw_output, depth_dir, scene;
  bool eval = false;
  int llffhold = 8;
  MeshExtractionOptions options;
  bool no_post = false, no_color = false;
  int progress_every = 10;
};

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<MeshArgs>();
  auto* cmd = app.add_subcommand("mesh", "Extract a mesh from a trained run (TSDF fusion of rendered depth)");
  cmd->add_option("run", a->run_dir, "Run folder written by `atlasgs train`");
  cmd->add_option("--depth-dir", a->depth_dir, "Fuse these depth maps (<stem>.npy) instead of a run's renders");
  cmd->add_option("--scene", a->scene, "With --depth-dir: the dataset whose cameras the maps belong to");
  cmd->add_flag("--eval", a->eval, "With --depth-dir: hold out every --llffhold-th view, as `train --set eval=true`");
  cmd->add_option("--llffhold", a->llffhold, "With --eval: the hold-out stride")->capture_default_str();
  cmd->add_option("-o,--output", a->output, "Output mesh PLY (after cluster filtering)")->required();
  cmd->add_option("--raw", a->raw_output, "Also write the unfiltered fused mesh here (the reference's fuse.ply)");
  a->options.tsdf.voxel_size = 0;
  cmd->add_option("--voxel", a->options.tsdf.voxel_size,
                  "TSDF voxel size in metres (0: the run's anchor voxel, as the reference; with --depth-dir: 0.01)")
      ->capture_default_str();
  cmd->add_option("--sdf-trunc", a->options.tsdf.sdf_trunc, "Truncation in metres (< 0: --trunc-voxels voxels)")
      ->capture_default_str();
  cmd->add_option("--trunc-voxels", a->options.tsdf.truncation_voxels, "Truncation in voxels")->capture_default_str();
  cmd->add_option("--depth-cut", a->options.tsdf.depth_cut, "Ignore depths beyond this (metres)")->capture_default_str();
  cmd->add_option("--num-clusters", a->options.clusters.num_clusters, "Keep this many largest clusters")
      ->capture_default_str();
  cmd->add_option("--min-cluster-triangles", a->options.clusters.min_triangles, "Always drop smaller clusters")
      ->capture_default_str();
  cmd->add_option("--min-alpha", a->options.min_alpha,
                  "Do not fuse pixels whose rendered opacity is below this (0: all, as the reference)")
      ->capture_default_str();
  cmd->add_flag("--no-post", a->no_post, "Skip the cluster filtering");
  cmd->add_flag("--no-color", a->no_color, "Fuse depth only (no vertex colours)");
  cmd->add_option("--progress-every", a->progress_every, "Print progress every N views")->capture_default_str();
  return [a] {
    ATLASGS_CHECK(a->options.tsdf.voxel_size >= 0, "mesh: --voxel must be >= 0 (0: the run's anchor voxel), got ",
                  a->options.tsdf.voxel_size);
    a->options.post_process = !a->no_post;
    a->options.voxel_from_run = a->options.tsdf.voxel_size == 0 && a->depth_dir.empty();
    if (a->options.tsdf.voxel_size == 0 && !a->depth_dir.empty()) a->options.tsdf.voxel_size = 0.01;
    a->options.tsdf.use_color = !a->no_color;
    const int every = std::max(1, a->progress_every);
    const bool from_depth = !a->depth_dir.empty();
    ATLASGS_CHECK(from_depth != !a->run_dir.empty(), "mesh: give either a run folder or --depth-dir with --scene");
    ATLASGS_CHECK(!from_depth || !a->scene.empty(), "mesh: --depth-dir needs --scene (the dataset of the maps)");
    ATLASGS_CHECK(a->llffhold >= 2, "mesh: --llffhold must be >= 2");
    const MeshProgressCallback progress = [every](int done, int total) {
      if (done % every == 0 || done == total) std::cout << "fused " << done << "/" << total << " views" << std::endl;
    };
    const MeshExtractionResult r =
        from_depth ? ExtractMeshFromDepthMaps(a->scene, a->depth_dir, a->eval, a->llffhold, a->options, progress)
                   : ExtractMeshFromRun(a->run_dir, a->options, progress);
    if (!a->raw_output.empty()) WriteMeshPly(a->raw_output, r.fused);
    WriteMeshPly(a->output, r.mesh);
    if (!from_depth) std::printf("iteration %d, ", r.iteration);
    std::printf("%d views, voxel %.4g m, truncation %.4g m, depth cut %.4g m\n", r.views, r.tsdf.voxel_size,
                r.tsdf.Truncation(), r.tsdf.depth_cut);
    if (!from_depth)
      std::printf("pixels: %lld fused, %lld (%.2f %%) left out below opacity %.3g\n", (long long)r.pixels_fused,
                  (long long)r.pixels_below_min_alpha,
                  100.0 * r.pixels_below_min_alpha / std::max<int64_t>(1, r.pixels_fused + r.pixels_below_min_alpha),
                  a->options.min_alpha);
    std::printf("fused: %zu vertices, %zu triangles\n", r.fused.vertices.size(), r.fused.triangles.size());
    if (a->options.post_process)
      std::printf("clusters: %zu, kept %zu (>= %zu triangles) -> %zu vertices, %zu triangles\n", r.clusters.clusters,
                  r.clusters.kept_clusters, r.clusters.threshold, r.mesh.vertices.size(), r.mesh.triangles.size());
    std::printf("time: render %.1f s, fuse %.1f s, post %.1f s; wrote %s\n", r.render_seconds, r.fuse_seconds,
                r.post_seconds, a->output.c_str());
    return 0;
  };
}

const CommandRegistration kRegistration{"mesh", &Setup};

}  // namespace
}  // namespace atlasgs
