#include "atlasgs/report/ablation.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "atlasgs/report/test_util.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Ablation, ProtocolFromScene) {
  const fs::path dir = MakeTestDir();
  fs::create_directories(dir / "street/gt");
  std::ofstream(dir / "street/gt/scene.json") << R"({"scene": "street"})";
  EXPECT_EQ(ProtocolForScene(dir / "street"), "street");
  fs::create_directories(dir / "room/gt");
  std::ofstream(dir / "room/gt/scene.json") << R"({"scene": "room"})";
  EXPECT_EQ(ProtocolForScene(dir / "room"), "replica");
  EXPECT_EQ(ProtocolForScene(dir / "nothing"), "replica");
}

TEST(Ablation, BadRowsAndKeysFailBeforeTraining) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = report_testing::TinyRoom(dir / "scene", 4);
  AblationOptions o;
  o.preset = "test";
  o.rows = {"full", "nope"};
  EXPECT_THROW(RunAblation(scene, dir / "out", o), Error);
  o.rows = {"full"};
  o.settings = {"no.such_key=1"};
  try {
    RunAblation(scene, dir / "out", o);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no.such_key"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "full"));
}

// Two rows with the test preset on a tiny synth room: run folders, metrics, the tables, and a
// second invocation that skips both finished rows.
TEST(Ablation, TwoRowsProduceTablesAndResume) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = report_testing::TinyRoom(dir / "scene");
  AblationOptions o;
  o.preset = "test";
  o.settings = {"iterations=30", "checkpoints=[1.0]"};
  o.rows = {"2dgs", "full"};
  o.mesh.tsdf.voxel_size = 0.03;
  o.samples = 20000;
  int steps = 0;
  const AblationResult r = RunAblation(scene, dir / "out", o, [&](const std::string&, const StepReport&) { ++steps; });
  ASSERT_EQ(r.rows.size(), 2u);
  EXPECT_GT(steps, 0);
  for (const auto& row : r.rows) {
    EXPECT_FALSE(row.skipped);
    const fs::path d = dir / "out" / row.name;
    EXPECT_TRUE(fs::exists(d / "mesh.ply")) << row.name;
    EXPECT_TRUE(fs::exists(d / "metrics.json")) << row.name;
    EXPECT_EQ(row.record["iteration"], 30);
    EXPECT_EQ(row.record["protocol"], "replica");
    EXPECT_GT(row.record["metrics"]["fscore"].get<double>(), 0);
    EXPECT_GT(row.record["total_seconds"].get<double>(), 0);
    // The synth scene's labels give per-class metrics; every point of the room has a class.
    const nlohmann::json& pc = row.record["metrics"]["per_class"];
    ASSERT_TRUE(pc.is_object()) << row.name;
    size_t num_gt = 0;
    for (const char* c : {"wall", "floor", "ceiling", "other"}) num_gt += pc[c]["num_gt"].get<size_t>();
    EXPECT_EQ(num_gt, row.record["metrics"]["num_gt_points"].get<size_t>());
    EXPECT_TRUE(pc["floor"]["recall"].is_number());
  }
  EXPECT_EQ(r.rows[0].record["model"], "2dgs");
  EXPECT_EQ(r.rows[1].record["model"], "atlasgs");
  const nlohmann::json j = nlohmann::json::parse(Slurp(r.json));
  ASSERT_EQ(j["rows"].size(), 2u);
  EXPECT_EQ(j["rows"][0]["row"], "2dgs");
  const std::string md = Slurp(r.markdown);
  EXPECT_NE(md.find("| 2dgs | model=2dgs structure.l3d=false structure.l2d=false structure.wall_planes=false "
                    "structure.wall_planes_2d=false | 30 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| full | - | 30 |"), std::string::npos) << md;
  EXPECT_NE(md.find("CD [cm]"), std::string::npos);
  EXPECT_NE(md.find("| row | wall P | wall R | wall F | floor P |"), std::string::npos) << md;
  char wall_f[32];
  std::snprintf(wall_f, sizeof(wall_f), "%.2f |",
                100 * r.rows[1].record["metrics"]["per_class"]["wall"]["fscore"].get<double>());
  EXPECT_NE(md.find(wall_f), std::string::npos) << wall_f << "\n" << md;
  EXPECT_EQ(j["labels"], (scene / "gt" / "mesh_labels.npy").string());
  char f[32];
  std::snprintf(f, sizeof(f), "%.2f", 100 * r.rows[1].record["metrics"]["fscore"].get<double>());
  EXPECT_NE(md.find(f), std::string::npos) << f << "\n" << md;

  const AblationResult again = RunAblation(scene, dir / "out", o);
  ASSERT_EQ(again.rows.size(), 2u);
  EXPECT_TRUE(again.rows[0].skipped && again.rows[1].skipped);
  EXPECT_EQ(Slurp(again.json), Slurp(r.json));
  // A later invocation for one row keeps the other finished rows in the table.
  AblationOptions only_full = o;
  only_full.rows = {"full"};
  const AblationResult one = RunAblation(scene, dir / "out", only_full);
  ASSERT_EQ(one.rows.size(), 1u);
  EXPECT_EQ(Slurp(one.json), Slurp(r.json));
  EXPECT_EQ(Slurp(one.markdown), Slurp(r.markdown));
  // A row evaluated before the per-class metrics existed is evaluated again from its mesh.
  {
    nlohmann::json old_record = nlohmann::json::parse(Slurp(dir / "out" / "full" / "row.json"));
    old_record["metrics"].erase("per_class");
    std::ofstream(dir / "out" / "full" / "row.json") << old_record.dump(2);
    int old_steps = 0;
    const AblationResult again2 = RunAblation(scene, dir / "out", only_full, [&](const std::string&, const StepReport&) { ++old_steps; });
    EXPECT_EQ(old_steps, 0);
    ASSERT_EQ(again2.rows.size(), 1u);
    EXPECT_TRUE(again2.rows[0].record["metrics"]["per_class"].is_object());
    // From mesh.ply (ASCII PLY: rounded vertices), not the mesh in memory: near, not equal.
    EXPECT_NEAR(again2.rows[0].record["metrics"]["fscore"].get<double>(),
                r.rows[1].record["metrics"]["fscore"].get<double>(), 0.01);
  }
  // Another protocol: the finished row is evaluated again from its mesh, without training; a row of
  // the folder not asked for keeps its old protocol and stays out of the table.
  AblationOptions city = only_full;
  city.protocol = "matrixcity";
  int city_steps = 0;
  const AblationResult re = RunAblation(scene, dir / "out", city, [&](const std::string&, const StepReport&) { ++city_steps; });
  EXPECT_EQ(city_steps, 0);
  ASSERT_EQ(re.rows.size(), 1u);
  EXPECT_EQ(re.rows[0].record["protocol"], "matrixcity");
  EXPECT_EQ(nlohmann::json::parse(Slurp(dir / "out" / "full" / "metrics.json"))["protocol"], "matrixcity");
  const nlohmann::json jc = nlohmann::json::parse(Slurp(re.json));
  ASSERT_EQ(jc["rows"].size(), 1u);
  EXPECT_EQ(jc["rows"][0]["row"], "full");
  EXPECT_EQ(nlohmann::json::parse(Slurp(dir / "out" / "2dgs" / "row.json"))["protocol"], "replica");
  // Another GT mesh under the same protocol (e.g. a regenerated scene): evaluated again as well.
  TriangleMesh gt = ReadMeshPly(scene / "gt" / "mesh.ply");
  ASSERT_GT(gt.triangles.size(), 1u);
  gt.triangles.pop_back();
  WriteMeshPly(dir / "gt_changed.ply", gt);
  AblationOptions changed = city;
  changed.gt_mesh = dir / "gt_changed.ply";
  int changed_steps = 0;
  const AblationResult rg =
      RunAblation(scene, dir / "out", changed, [&](const std::string&, const StepReport&) { ++changed_steps; });
  EXPECT_EQ(changed_steps, 0);
  ASSERT_EQ(rg.rows.size(), 1u);
  EXPECT_EQ(rg.rows[0].record["metrics"]["gt_triangles"], gt.triangles.size());
  const AblationResult same = RunAblation(scene, dir / "out", changed);
  EXPECT_EQ(Slurp(same.json), Slurp(rg.json)) << "the same GT again: nothing is re-evaluated";
}

}  // namespace
}  // namespace atlasgs
