// `atlasgs eval --mesh pred.ply --gt gt.ply [--protocol replica|scannet|scannetpp|matrixcity|street]
// [--scene <dir>] [--labels gt_face_labels.npy]`: surface metrics (docs/evaluation.md), per class when
// the GT has face labels (--labels, or <scene>/gt/mesh_labels.npy for <scene>/gt/mesh.ply), a human
// table and metrics.json.
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/eval/labels.h"
#include "atlasgs/eval/protocol.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;
namespace {

struct EvalArgs {
  std::string mesh, gt, protocol = "replica", scene, output, labels;
  double threshold = -1, downsample = -1;
  int64_t samples = -1;
  uint64_t seed = 0;
  int pose_stride = 1;
  bool frustum_cull = false, visible_gt = false;
  double visible_depth_cut = -1, visible_max_edge = -1;
};

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  auto* cmd = app.add_subcommand("eval", "Evaluate a predicted mesh against a GT mesh (Acc, Comp, Chamfer, P, R, F, NC)");
  cmd->add_option("--mesh", a->mesh, "Predicted mesh PLY")->required();
  cmd->add_option("--gt", a->gt, "Ground-truth mesh (PLY/OBJ, anything Open3D reads)")->required();
  cmd->add_option("--protocol", a->protocol, "replica | scannet | scannetpp | matrixcity | street")->capture_default_str();
  cmd->add_option("--scene", a->scene, "Dataset whose poses and intrinsics the culling uses (scannet*, street, --visible-gt)");
  cmd->add_option("--pose-stride", a->pose_stride, "Use every N-th pose of --scene for culling")->capture_default_str();
  cmd->add_flag("--frustum-cull", a->frustum_cull,
                "Also drop prediction faces no --scene camera sees (MonoSDF cull_mesh.py; no occlusion test)");
  cmd->add_flag("--visible-gt", a->visible_gt,
                "Cut the GT to what the --scene cameras see (the street protocol's step; not in the reference)");
  cmd->add_option("--visible-depth-cut", a->visible_depth_cut,
                  "Visible GT: ignore what lies beyond this z-depth (default 10 m, the mesh fusion's cut)");
  cmd->add_option("--visible-max-edge", a->visible_max_edge,
                  "Visible GT: split GT triangles to at most this edge (default 0.1 m)");
  cmd->add_option("--threshold", a->threshold, "Distance threshold in metres (default: the protocol's 0.05)");
  cmd->add_option("--samples", a->samples, "Surface samples per mesh (0 = mesh vertices; default: the protocol's)");
  cmd->add_option("--downsample", a->downsample, "Voxel downsampling in metres (0 = none; default: the protocol's)");
  cmd->add_option("--seed", a->seed, "Seed of the surface sampling")->capture_default_str();
  cmd->add_option("--labels", a->labels,
                  "Per-face class labels of the GT (.npy, 0 wall 1 floor 2 ceiling 3 other) for per-class metrics "
                  "(default: <scene>/gt/mesh_labels.npy when --gt is <scene>/gt/mesh.ply)");
  cmd->add_option("-o,--output", a->output, "metrics.json path (default: next to --mesh)");
  return [a] {
    ProtocolSpec p = GetProtocol(a->protocol);
    if (a->threshold >= 0) p.metrics.threshold = a->threshold;
    if (a->samples >= 0) p.surface_samples = size_t(a->samples);
    if (a->downsample >= 0) p.downsample_voxel = a->downsample;
    p.seed = a->seed;
    p.frustum_cull = a->frustum_cull;
    p.gt_visible_cull |= a->visible_gt;
    if (a->visible_depth_cut >= 0) p.visibility.depth_cut = a->visible_depth_cut;
    if (a->visible_max_edge >= 0) p.visibility.max_edge = a->visible_max_edge;
    ATLASGS_CHECK(a->pose_stride >= 1, "--pose-stride must be >= 1, got ", a->pose_stride);
    std::vector<Camera> cameras;
    if (!a->scene.empty()) {
      DatasetOptions dopt;
      dopt.load_images = false;
      dopt.load_priors = false;
      const Dataset ds = LoadDataset(a->scene, dopt);
      for (size_t i = 0; i < ds.frames.size(); i += a->pose_stride) cameras.push_back(ds.frames[i].camera);
    }
    ATLASGS_CHECK(!p.refuse_cull || !cameras.empty(), "--protocol ", p.name,
                  " culls the prediction by re-fusion from the scene's poses: pass --scene <dataset folder>");
    ATLASGS_CHECK(!p.frustum_cull || !cameras.empty(), "--frustum-cull needs --scene <dataset folder>");
    ATLASGS_CHECK(!p.gt_visible_cull || !cameras.empty(), "--protocol ", p.name,
                  (a->visible_gt ? " --visible-gt" : ""),
                  " cuts the GT to what the scene's cameras see: pass --scene <dataset folder>");
    const TriangleMesh pred = ReadMeshPly(a->mesh);
    const TriangleMesh gt = ReadMeshPly(a->gt);
    const GtLabels labels = ResolveGtLabels(a->labels, a->scene, a->gt, gt.triangles.size());
    if (!labels.note.empty()) std::cout << labels.note << "\n";
    const EvalReport r = EvaluateMesh(
        pred, gt, p, cameras,
        [](int done, int total) {
          if (done % 20 == 0 || done == total) std::cout << "culling: fused " << done << "/" << total << " views" << std::endl;
        },
        labels.faces);
    std::cout << "pred " << a->mesh << ": " << r.pred_vertices << " vertices, " << r.pred_triangles << " triangles";
    if (r.culled_triangles != r.pred_triangles) std::cout << " (" << r.culled_triangles << " after culling)";
    std::cout << "\ngt   " << a->gt << ": " << r.gt_vertices << " vertices, " << r.gt_triangles << " triangles";
    if (p.gt_visible_cull)
      std::cout << " (" << r.gt_visible_triangles << " of at most " << p.visibility.max_edge << " m seen within "
                << p.visibility.depth_cut << " m)";
    std::cout << "\n";
    std::cout << FormatTable(r);
    const fs::path out = a->output.empty() ? fs::path(a->mesh).parent_path() / "metrics.json" : fs::path(a->output);
    nlohmann::json j = ToJson(r);
    j["mesh"] = a->mesh;
    j["gt"] = a->gt;
    if (!a->scene.empty()) j["scene"] = a->scene;
    if (!labels.faces.empty()) j["labels"] = labels.path.string();
    WriteTextFileDurable(out, j.dump(2) + "\n");
    std::cout << "wrote " << out.string() << "\n";
    return 0;
  };
}

const CommandRegistration kRegistration{"eval", &Setup};

}  // namespace
}  // namespace atlasgs
