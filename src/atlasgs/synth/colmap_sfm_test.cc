#include "atlasgs/synth/colmap_sfm.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

// `synth --sfm colmap` on a small room: COLMAP's cloud lies on the rendered surface, is far sparser
// than the simulated one, leaves the plain walls and ceiling nearly empty, and loads as the scene's
// cloud with tracks.
TEST(SynthColmap, TriangulatesTheRenderedImagesOnTheSurfaceAndSparselyOnPlainWalls) {
  SynthOptions o;
  o.num_views = 24;
  o.width = 320;
  o.height = 240;
  o.seed = 2;
  o.sfm = SfmSource::kColmap;
  o.colmap.num_threads = 2;
  const fs::path root = MakeTestDir();
  const fs::path dir = root / "colmap_room";
  const SynthSummary s = GenerateDataset(o, dir);
  SynthOptions simulated = o;
  simulated.sfm = SfmSource::kSimulated;
  const SynthSummary sim = GenerateDataset(simulated, root / "simulated_room");

  EXPECT_GT(s.sfm.points, 150);
  EXPECT_LT(s.sfm.points, sim.sfm.points / 3);
  // 24 views round a room are far apart: only some pairs match (the 80-view room: 64 of 80 images).
  EXPECT_GE(s.sfm.images_with_points, 4);
  // Triangulated at the true poses: most points sit on the surface (the goal of issue 17: median
  // within 2 cm of the GT mesh).
  EXPECT_LT(s.sfm.median_distance_m, 0.02);
  EXPECT_LE(s.sfm.p90_distance_m, s.sfm.max_distance_m);
  // Plain painted walls and ceiling give SIFT little: far fewer points than the textured floor and
  // furniture (the simulation, with its corner-response sampling, is kinder).
  const auto& l = s.sfm.points_per_label_within_5cm;
  EXPECT_LT(l[0] + l[2], l[1] + l[3]);

  const Dataset ds = LoadDataset(dir);
  EXPECT_EQ(static_cast<int>(ds.points.size()), s.sfm.points);
  ASSERT_TRUE(ds.points.HasTracks());
  for (const auto& t : ds.points.tracks) {
    EXPECT_GE(t.size(), 2u);
    for (uint32_t f : t) EXPECT_LT(f, ds.frames.size());
  }
  std::ifstream in(dir / "gt" / "scene.json");
  const nlohmann::json info = nlohmann::json::parse(in);
  EXPECT_EQ(info.at("sfm").at("source"), "colmap");
  EXPECT_EQ(info.at("sfm").at("points").get<int>(), s.sfm.points);
  EXPECT_EQ(info.at("rendering").at("sfm"), "colmap");
  EXPECT_TRUE(fs::exists(dir / "colmap" / "logs" / "point_triangulator.log"));
}

TEST(SynthColmap, ParsesTheSource) {
  EXPECT_EQ(ParseSfmSource("colmap"), SfmSource::kColmap);
  EXPECT_EQ(ParseSfmSource("simulated"), SfmSource::kSimulated);
  EXPECT_THROW(ParseSfmSource("mapper"), Error);
  SynthOptions o;
  o.ApplyRealism(RealismLevel::kHigh);
  EXPECT_EQ(o.sfm, SfmSource::kColmap);
}

}  // namespace
}  // namespace atlasgs
