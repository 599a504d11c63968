// `atlasgs view <run> -o <dir>`: an interactive page of the run's mesh, splats and cameras that
// opens offline from a file:// URL (see viewer/viewer_page.h).
#include <cstdio>

#include "atlasgs/cli/command.h"
#include "atlasgs/viewer/viewer_page.h"

namespace atlasgs {
namespace {

struct ViewArgs {
  std::string run_dir, output, scene, mesh, gt;
  bool no_splats = false;
  ViewerOptions options;
};

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<ViewArgs>();
  auto* cmd = app.add_subcommand("view", "Write an offline viewer page of a run: mesh, splats, cameras (open index.html)");
  cmd->add_option("run", a->run_dir, "Run folder written by `atlasgs train`")->required();
  cmd->add_option("-o,--output", a->output, "Output folder (default: <run>/viewer)");
  cmd->add_option("--scene", a->scene, "Dataset folder (default: the run's)");
  cmd->add_option("--mesh", a->mesh, "Mesh to show (default: <run>/mesh.ply if present)");
  cmd->add_option("--gt", a->gt, "GT mesh for the error colours (default: <scene>/gt/mesh.ply if present)");
  cmd->add_option("--max-triangles", a->options.max_triangles, "Decimate meshes past this many triangles")
      ->capture_default_str();
  cmd->add_option("--max-splats", a->options.max_splats, "Keep the splats that contribute most past this (0: all)")
      ->capture_default_str();
  cmd->add_flag("--no-splats", a->no_splats, "Leave the splats out (a smaller page)");
  cmd->add_option("--error-max", a->options.error_max, "Top of the error colour scale, metres")->capture_default_str();
  return [a] {
    ViewerOptions o = a->options;
    o.scene = a->scene;
    o.mesh = a->mesh;
    o.gt_mesh = a->gt;
    o.splats = !a->no_splats;
    const std::filesystem::path out = a->output.empty() ? std::filesystem::path(a->run_dir) / "viewer" : std::filesystem::path(a->output);
    const ViewerSummary s = WriteViewer(a->run_dir, out, o);
    std::printf("view: mesh %zu vertices, %zu triangles (%s %zu / %zu)%s; %zu of %zu splats; %zu cameras\n",
                s.mesh_vertices, s.mesh_triangles,
                s.mesh_triangles < s.source_triangles ? "decimated from" : "all of the mesh file's", s.source_vertices,
                s.source_triangles,
                s.gt_triangles ? ", error colours against the GT" : "", s.splats, s.source_splats, s.cameras);
    if (s.gt_triangles)
      std::printf("view: distance to the GT: mean %.2f cm, %.1f %% of the vertices within %.1f cm\n", s.mean_error_cm,
                  100 * s.within_error_max, 100 * o.error_max);
    std::printf("view: %.1f MB of data, %.1f s; open %s\n", s.data_bytes / 1e6, s.seconds,
                std::filesystem::absolute(s.index_html).lexically_normal().c_str());
    return 0;
  };
}

const CommandRegistration kRegistration{"view", &Setup};

}  // namespace
}  // namespace atlasgs
