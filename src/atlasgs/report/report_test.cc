#include "atlasgs/report/html_report.h"

#include <gtest/gtest.h>
#include <stb/stb_image.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "atlasgs/eval/protocol.h"
#include "atlasgs/mesh/extract_mesh.h"
#include "atlasgs/report/svg_chart.h"
#include "atlasgs/report/test_util.h"
#include "atlasgs/train/render_views.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

TEST(ReportHelpers, Base64AndPng) {
  EXPECT_EQ(Base64({'M', 'a', 'n'}), "TWFu");
  EXPECT_EQ(Base64({'M', 'a'}), "TWE=");
  EXPECT_EQ(Base64({'M'}), "TQ==");
  ImageU8 img{5, 3, 3, std::vector<uint8_t>(45)};
  for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = uint8_t(17 * i);
  const std::string uri = PngDataUri(img);
  ASSERT_EQ(uri.rfind("data:image/png;base64,", 0), 0u);
  const std::vector<uint8_t> png = report_testing::DecodeBase64(uri.substr(22));
  int w, h, c;
  uint8_t* px = stbi_load_from_memory(png.data(), int(png.size()), &w, &h, &c, 3);
  ASSERT_NE(px, nullptr);
  EXPECT_EQ(w, 5);
  EXPECT_EQ(h, 3);
  EXPECT_TRUE(std::equal(img.pixels.begin(), img.pixels.end(), px));
  stbi_image_free(px);
}

TEST(ReportHelpers, NiceTicksAndCharts) {
  EXPECT_EQ(NiceTicks(0, 5, 5), (std::vector<double>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(NiceTicks(0, 100, 5), (std::vector<double>{0, 20, 40, 60, 80, 100}));
  const std::string svg = LineChartSvg({{"a<b", {1, 2, 3}, {1, 0.1, 0.01}}}, {"t", "x", "y", 400, 200, true});
  EXPECT_NE(svg.find("<polyline"), std::string::npos);
  EXPECT_NE(svg.find("a&lt;b"), std::string::npos);
  EXPECT_NE(LineChartSvg({}, {}).find("no data"), std::string::npos);
}

// A street's run renders its learned sky behind the surfels: the report's held-out PSNR is the one
// `render` measures (the report opens the run without priors, so the sky comes from the checkpoint).
// Without the sky the report scored the streets' test views 5.4-6.0 dB where render measured 25.6-29.7 dB.
TEST(Report, StreetReportRendersTheLearnedSky) {
  const fs::path dir = MakeTestDir();
  GenerateDataset(SmallSceneOptions(SynthSceneType::kStreet), dir / "street");
  report_testing::ShortRun(dir / "street", dir / "run", "atlasgs", 20, /*eval=*/true);
  const RenderViewsReport rendered = RenderViews(dir / "run", "test", dir / "rendered");
  ReportOptions o;
  o.num_views = 1;
  o.mesh_views = 0;
  const ReportSummary s = WriteReport(dir / "run", o);
  ASSERT_EQ(s.split, "test");
  ASSERT_EQ(s.metric_views, static_cast<int>(rendered.views.size()));
  EXPECT_NEAR(s.mean_psnr, rendered.mean_psnr, 1e-9);
  EXPECT_NEAR(s.mean_ssim, rendered.mean_ssim, 1e-9);
}

// End to end: a test-preset run on a tiny synth room -> mesh -> eval metrics.json -> report.html with
// every section and decodable embedded images. 60 iterations: after 30 the held-out PSNR sat at 4.9-5.1 dB,
// on either side of the check depending on float summation order (the torch and the fused decoder
// diverge from iteration 10 on at 1e-5 and then chaotically); after 60 it is 6.2-6.7 dB.
TEST(Report, EndToEndOnTinyRun) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = report_testing::TinyRoom(dir / "scene", 9);
  report_testing::ShortRun(scene, dir / "run", "atlasgs", 60, /*eval=*/true);
  MeshExtractionOptions mo;
  mo.tsdf.voxel_size = 0.03;
  const MeshExtractionResult mesh = ExtractMeshFromRun(dir / "run", mo);
  ASSERT_GT(mesh.mesh.triangles.size(), 100u);
  WriteMeshPly(dir / "run/mesh.ply", mesh.mesh);
  ProtocolSpec p = GetProtocol("replica");
  p.surface_samples = 20000;
  const EvalReport er = EvaluateMesh(mesh.mesh, ReadMeshPly(scene / "gt/mesh.ply"), p);
  std::ofstream(dir / "run/metrics.json") << ToJson(er).dump(2);

  ReportOptions o;
  o.num_views = 2;
  o.mesh_views = 2;
  o.mesh_image_width = 96;
  const ReportSummary s = WriteReport(dir / "run", o);
  EXPECT_EQ(s.path, dir / "run/report.html");
  EXPECT_EQ(s.split, "test");  // 9 views, every 8th held out: 2 test views
  EXPECT_EQ(s.metric_views, 2);
  EXPECT_GT(s.mean_psnr, 5);
  EXPECT_TRUE(s.has_mesh && s.has_gt && s.has_mesh_metrics);
  EXPECT_EQ(s.images, 2 * 5 + 2 + 1);

  std::ifstream in(s.path);
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string html = buf.str();
  for (const char* needle : {"<section id=\"run\">", "<section id=\"metrics\">", "<section id=\"curves\">",
                             "<section id=\"views\">", "<section id=\"mesh\">", "F-score", "Chamfer", "PSNR (test",
                             "<polyline", "linearGradient", "GT RGB", "semantics", "</html>"})
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  char fscore[32];
  std::snprintf(fscore, sizeof(fscore), "%.2f %%", 100 * er.metrics.fscore);
  EXPECT_NE(html.find(fscore), std::string::npos) << fscore;
  // Every embedded image decodes; the view maps have the training resolution, mesh renders 96 wide.
  // (Found with find(), not std::regex: libstdc++'s regex recurses once per character and overflows
  // the stack on a long base64 run under AddressSanitizer.)
  const std::string prefix = "data:image/png;base64,";
  int decoded = 0, mesh_sized = 0;
  for (size_t at = html.find(prefix); at != std::string::npos; at = html.find(prefix, at + 1)) {
    const size_t begin = at + prefix.size();
    const size_t end = html.find('"', begin);
    ASSERT_NE(end, std::string::npos);
    const std::string base64 = html.substr(begin, end - begin);
    ASSERT_EQ(base64.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/="),
              std::string::npos);
    const std::vector<uint8_t> png = report_testing::DecodeBase64(base64);
    int w = 0, h = 0, c = 0;
    ASSERT_EQ(stbi_info_from_memory(png.data(), int(png.size()), &w, &h, &c), 1);
    EXPECT_TRUE((w == 64 && h == 48) || w == 96) << w << "x" << h;
    mesh_sized += w == 96;
    ++decoded;
  }
  EXPECT_EQ(decoded, s.images);
  EXPECT_EQ(mesh_sized, 3);

  // Without <run>/viewer no link; with it, a link relative to where the report is written.
  EXPECT_FALSE(s.has_viewer);
  EXPECT_EQ(html.find("viewer-link"), std::string::npos);
  fs::create_directories(dir / "run/viewer");
  std::ofstream(dir / "run/viewer/index.html") << "<html></html>";
  ReportOptions elsewhere = o;
  elsewhere.output = dir / "out/report.html";
  fs::create_directories(dir / "out");
  EXPECT_TRUE(WriteReport(dir / "run", elsewhere).has_viewer);
  std::ifstream linked_in(elsewhere.output);
  std::stringstream linked;
  linked << linked_in.rdbuf();
  EXPECT_NE(linked.str().find("<a href=\"../run/viewer/index.html\">"), std::string::npos);

  // Missing inputs named in the error.
  ReportOptions bad;
  bad.eval_json = dir / "nope.json";
  try {
    WriteReport(dir / "run", bad);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nope.json"), std::string::npos) << e.what();
  }
  EXPECT_THROW(WriteReport(dir / "missing_run"), Error);
}

}  // namespace
}  // namespace atlasgs
