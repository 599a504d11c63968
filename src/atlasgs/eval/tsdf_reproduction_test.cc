// TSDF fusion (atlasgs_mesh_fusion) of exact depth maps rendered from a synthetic scene's GT mesh
// reproduces the mesh. Lives with the metrics it is measured by.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>

#include "atlasgs/eval/mesh_metrics.h"
#include "atlasgs/mesh/tsdf_fusion.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

TEST(TsdfReproduction, FusedGtDepthOfSynthRoomMatchesGtMesh) {
  const fs::path dir = MakeTestDir();
  SynthOptions so;
  so.num_views = 8;
  so.width = 128;
  so.height = 96;
  so.seed = 3;
  so.prior_noise = PriorNoiseLevel::kNone;
  so.aa_grid = 1;
  so.sfm_candidates_per_view = 100;
  GenerateDataset(so, dir);
  const TriangleMesh gt = ReadMeshPly(dir / "gt/mesh.ply");

  std::ifstream in(dir / "gt/cameras.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  TsdfOptions topt;  // the reference's 5-voxel truncation and 10 m depth cut, at a 2 cm voxel
  topt.voxel_size = 0.02;
  topt.use_color = false;
  TsdfFusion fusion(topt);
  SurfacePoints visible_gt;  // GT surface seen by the cameras: back-projected pixel centres
  for (const auto& f : j.at("frames")) {
    Camera cam;
    cam.intrinsics = {f.at("width"), f.at("height"), f.at("fx"), f.at("fy"), f.at("cx"), f.at("cy")};
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = f.at("cam_from_world")[r][c];
    cam.cam_from_world = Rigid3::FromMatrix(m);
    const std::string name = f.at("name");
    const NpyArray depth_npy = ReadNpy(dir / "gt/depth" / (fs::path(name).stem().string() + ".npy"));
    ASSERT_EQ(depth_npy.shape, (std::vector<int64_t>{cam.intrinsics.height, cam.intrinsics.width}));
    const std::vector<float> depth = depth_npy.ToFloat();
    fusion.Integrate(cam, depth.data());
    const Eigen::Vector3d o = cam.Center();
    for (int y = 0; y < cam.intrinsics.height; ++y)
      for (int x = 0; x < cam.intrinsics.width; ++x) {
        const float d = depth[size_t(y) * cam.intrinsics.width + x];
        if (d > 0 && d < topt.depth_cut) visible_gt.points.push_back(o + d * cam.RayDirectionInWorld(x + 0.5, y + 0.5));
      }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const TriangleMesh fused = fusion.Extract();
  ASSERT_GT(fused.triangles.size(), 1000u);
  const SurfacePoints fused_samples = SampleSurface(fused, 200000, 1);
  // Precision against the whole GT surface (densely sampled), recall over what the cameras saw.
  const ReconstructionMetrics to_gt = ComputeMetrics(fused_samples, SampleSurface(gt, 1000000, 2), {});
  const ReconstructionMetrics from_seen = ComputeMetrics(fused_samples, visible_gt, {});
  const double p = to_gt.precision, r = from_seen.recall;
  const double f = 2 * p * r / (p + r);
  LogInfo("TSDF reproduction: ", fused.vertices.size(), " vertices, precision ", p, " recall ", r, " F ", f,
          ", accuracy ", to_gt.accuracy, " m, completeness ", from_seen.completeness, " m (",
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), " s for extraction+metrics)");
  EXPECT_GE(f, 0.99);
  EXPECT_LT(to_gt.accuracy, 0.02);
  EXPECT_LT(from_seen.completeness, 0.02);
}

}  // namespace
}  // namespace atlasgs
