#include "atlasgs/mesh/extract_mesh.h"

#include <gtest/gtest.h>

#include "atlasgs/synth/dataset.h"
#include "atlasgs/train/train_options.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {

// A short training run, then extraction: every training view is fused, colours come along, and the
// surface lies where the model's surfels are (inside the GT room, which the SfM cloud initialises).
TEST(ExtractMesh, FusesEveryTrainingViewOfARun) {
  const auto dir = MakeTestDir();
  SynthOptions so;
  so.num_views = 6;
  so.width = 64;
  so.height = 48;
  so.seed = 5;
  so.sfm_candidates_per_view = 300;
  GenerateDataset(so, dir / "scene");
  TrainRunOptions run;
  run.scene = dir / "scene";
  run.run_dir = dir / "run";
  run.train = PresetOptions("test");
  run.train.iterations = 20;
  run.train.checkpoints = {1.0};
  RunTraining(run, nullptr, nullptr);

  MeshExtractionOptions o;
  o.tsdf.voxel_size = 0.03;
  int calls = 0, last_total = 0;
  const MeshExtractionResult r = ExtractMeshFromRun(run.run_dir, o, [&](int done, int total) {
    ++calls;
    EXPECT_EQ(done, calls);
    last_total = total;
  });
  EXPECT_EQ(r.iteration, 20);
  EXPECT_EQ(r.views, 6);
  EXPECT_EQ(calls, 6);
  EXPECT_EQ(last_total, 6);
  ASSERT_GT(r.fused.triangles.size(), 100u);
  EXPECT_LE(r.mesh.triangles.size(), r.fused.triangles.size());
  EXPECT_EQ(r.clusters.triangles_before, r.fused.triangles.size());
  EXPECT_EQ(r.mesh.vertex_colors.size(), r.mesh.vertices.size());
  const TriangleMesh gt = ReadMeshPly(dir / "scene/gt/mesh.ply");
  Eigen::Vector3d lo = gt.vertices[0], hi = gt.vertices[0];
  for (const auto& v : gt.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  size_t inside = 0;
  for (const auto& v : r.mesh.vertices)
    inside += ((v.array() > lo.array() - 0.3).all() && (v.array() < hi.array() + 0.3).all());
  EXPECT_GT(double(inside) / r.mesh.vertices.size(), 0.95);
  EXPECT_EQ(r.tsdf.voxel_size, 0.03);

  // Pixels below the opacity threshold are left out, counted against the views' rendered alpha.
  const TrainedRun trained = OpenTrainedRun(run.run_dir, /*load_priors=*/false);
  int64_t faint = 0;
  {
    torch::NoGradGuard no_grad;
    for (int v : trained.trainer->train_views()) {
      const Camera& camera = trained.dataset->frames[v].camera;
      const ViewMaps m = RenderView(trained.trainer->model().DecodeForView(camera), camera,
                                    trained.trainer->raster_settings());
      faint += (m.alpha < o.min_alpha).sum().item<int64_t>();
    }
  }
  EXPECT_EQ(r.pixels_below_min_alpha, faint);
  EXPECT_EQ(r.pixels_fused + r.pixels_below_min_alpha, 6 * 64 * 48);
  MeshExtractionOptions every_pixel = o, opaque_only = o;
  every_pixel.min_alpha = 0;
  opaque_only.min_alpha = 0.95;
  const MeshExtractionResult all = ExtractMeshFromRun(run.run_dir, every_pixel);
  const MeshExtractionResult opaque = ExtractMeshFromRun(run.run_dir, opaque_only);
  EXPECT_EQ(all.pixels_below_min_alpha, 0);
  EXPECT_GT(opaque.pixels_below_min_alpha, r.pixels_below_min_alpha);
  EXPECT_GE(all.fused.triangles.size(), r.fused.triangles.size());
  EXPECT_LT(opaque.fused.triangles.size(), all.fused.triangles.size());
  opaque_only.min_alpha = 1;
  EXPECT_THROW(ExtractMeshFromRun(run.run_dir, opaque_only), Error);

  // The voxel from the run: the test preset's anchor voxel, truncation 5 of those voxels.
  MeshExtractionOptions from_run;
  from_run.voxel_from_run = true;
  from_run.tsdf.voxel_size = 0;
  const MeshExtractionResult rr = ExtractMeshFromRun(run.run_dir, from_run);
  EXPECT_EQ(rr.tsdf.voxel_size, run.train.anchor.voxel_size);
  EXPECT_NEAR(rr.tsdf.Truncation(), 5 * run.train.anchor.voxel_size, 1e-12);
  EXPECT_NE(rr.fused.triangles.size(), r.fused.triangles.size());
  from_run.voxel_from_run = false;
  EXPECT_THROW(ExtractMeshFromRun(run.run_dir, from_run), Error);  // voxel 0 as given
}

// GT depth of the training views fused as a run's renders would be: the held-out views are left
// out, the surface stays inside the room, and a missing or mis-sized map is a clear error.
TEST(ExtractMesh, FusesGivenDepthMapsAtTheTrainingViews) {
  const auto dir = MakeTestDir();
  SynthOptions so;
  so.num_views = 9;
  so.width = 64;
  so.height = 48;
  so.seed = 5;
  so.sfm_candidates_per_view = 100;
  GenerateDataset(so, dir / "scene");
  MeshExtractionOptions o;
  o.tsdf.voxel_size = 0.03;
  o.tsdf.use_color = false;
  const MeshExtractionResult all = ExtractMeshFromDepthMaps(dir / "scene", dir / "scene/gt/depth", false, 8, o);
  EXPECT_EQ(all.views, 9);
  const MeshExtractionResult train = ExtractMeshFromDepthMaps(dir / "scene", dir / "scene/gt/depth", true, 8, o);
  EXPECT_EQ(train.views, 7);  // views 0 and 8 held out
  ASSERT_GT(train.mesh.triangles.size(), 1000u);
  const TriangleMesh gt = ReadMeshPly(dir / "scene/gt/mesh.ply");
  Eigen::Vector3d lo = gt.vertices[0], hi = gt.vertices[0];
  for (const auto& v : gt.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  for (const auto& v : train.mesh.vertices)
    ASSERT_TRUE((v.array() > lo.array() - 0.05).all() && (v.array() < hi.array() + 0.05).all()) << v.transpose();

  std::filesystem::remove(dir / "scene/gt/depth/000003.npy");
  try {
    ExtractMeshFromDepthMaps(dir / "scene", dir / "scene/gt/depth", true, 8, o);
    ADD_FAILURE() << "a missing depth map must be an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("000003.npy: no depth map for frame 000003.png"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace atlasgs
