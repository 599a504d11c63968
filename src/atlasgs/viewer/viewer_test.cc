#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "atlasgs/mesh/extract_mesh.h"
#include "atlasgs/report/mesh_render.h"
#include "atlasgs/report/test_util.h"
#include "atlasgs/util/testing.h"
#include "atlasgs/viewer/splat_records.h"
#include "atlasgs/viewer/viewer_assets.h"
#include "atlasgs/viewer/viewer_page.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;
using report_testing::DecodeBase64;

float FloatAt(const std::vector<uint8_t>& bytes, size_t offset) {
  float v;
  std::memcpy(&v, bytes.data() + offset, 4);
  return v;
}

SplatCloud OneSplat(const Eigen::Vector3f& position, float opacity_logit, float log_s0, float log_s1) {
  SplatCloud c;
  c.positions.push_back(position);
  c.normals.push_back({0, 0, 1});
  c.sh_dc.push_back({0.4f, -0.2f, 0.0f});
  c.opacity_logit.push_back(opacity_logit);
  c.log_scales.push_back({log_s0, log_s1, FlatThirdLogScale(log_s0, log_s1)});
  c.rotations.push_back(Eigen::Vector4f(0.5f, 0.5f, -0.5f, 0.5f));
  return c;
}

void Append(SplatCloud& to, const SplatCloud& from) {
  to.positions.insert(to.positions.end(), from.positions.begin(), from.positions.end());
  to.normals.insert(to.normals.end(), from.normals.begin(), from.normals.end());
  to.sh_dc.insert(to.sh_dc.end(), from.sh_dc.begin(), from.sh_dc.end());
  to.opacity_logit.insert(to.opacity_logit.end(), from.opacity_logit.begin(), from.opacity_logit.end());
  to.log_scales.insert(to.log_scales.end(), from.log_scales.begin(), from.log_scales.end());
  to.rotations.insert(to.rotations.end(), from.rotations.begin(), from.rotations.end());
}

TEST(SplatRecords, WritesTheSplatFormatAndDropsInvisibleSplats) {
  SplatCloud c = OneSplat({1.5f, -2.0f, 0.25f}, 0.0f, std::log(0.02f), std::log(0.01f));
  Append(c, OneSplat({0, 0, 0}, -10.0f, 0, 0));                 // alpha 4.5e-5: rounds to 0
  Append(c, OneSplat({NAN, 0, 0}, 2.0f, 0, 0));                 // a NaN centre
  const SplatRecords r = EncodeSplatRecords(c, 0);
  ASSERT_EQ(r.count, 1u);
  EXPECT_EQ(r.invisible, 2u);
  ASSERT_EQ(r.bytes.size(), kSplatRecordBytes);
  EXPECT_FLOAT_EQ(FloatAt(r.bytes, 0), 1.5f);
  EXPECT_FLOAT_EQ(FloatAt(r.bytes, 4), -2.0f);
  EXPECT_FLOAT_EQ(FloatAt(r.bytes, 8), 0.25f);
  EXPECT_NEAR(FloatAt(r.bytes, 12), 0.02f, 1e-7);  // linear scales
  EXPECT_NEAR(FloatAt(r.bytes, 16), 0.01f, 1e-7);
  EXPECT_NEAR(FloatAt(r.bytes, 20), 2e-6f, 1e-9);  // the flat axis: 1e-4 of the larger one
  // Colour: 0.5 + C0 * dc, x 255; alpha sigmoid(0) = 0.5.
  EXPECT_EQ(r.bytes[24], std::lround((0.5 + kShC0 * 0.4) * 255));
  EXPECT_EQ(r.bytes[25], std::lround((0.5 - kShC0 * 0.2) * 255));
  EXPECT_EQ(r.bytes[26], 128);
  EXPECT_EQ(r.bytes[27], 128);
  // Rotation (w, x, y, z) x 128 + 128.
  EXPECT_EQ(r.bytes[28], 192);
  EXPECT_EQ(r.bytes[29], 192);
  EXPECT_EQ(r.bytes[30], 64);
  EXPECT_EQ(r.bytes[31], 192);
}

TEST(SplatRecords, BudgetKeepsTheSplatsThatContributeMostInTheirOrder) {
  // Contribution = opacity x area: splat i has area e^(2 s_i) with the opacities below.
  const float logits[6] = {0, 3, -1, 1, 0, 2};
  const float log_s[6] = {-3, -4, -1, -2, -5, -2.5};
  SplatCloud c;
  for (int i = 0; i < 6; ++i) Append(c, OneSplat({float(i), 0, 0}, logits[i], log_s[i], log_s[i]));
  std::vector<std::pair<double, int>> contribution;
  for (int i = 0; i < 6; ++i)
    contribution.push_back({1 / (1 + std::exp(-logits[i])) * std::exp(2.0 * log_s[i]), i});
  std::sort(contribution.rbegin(), contribution.rend());
  std::vector<int> expected = {contribution[0].second, contribution[1].second, contribution[2].second};
  std::sort(expected.begin(), expected.end());
  const SplatRecords r = EncodeSplatRecords(c, 3);
  ASSERT_EQ(r.count, 3u);
  EXPECT_EQ(r.over_budget, 3u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(FloatAt(r.bytes, k * kSplatRecordBytes), float(expected[k])) << k;
}

TEST(ViewerAssets, BundleAndTemplateAreBuiltIn) {
  const std::string_view script = ViewerBundleScript();
  EXPECT_GT(script.size(), 500000u);  // three.js and Spark
  EXPECT_NE(script.find("atlasgsViewer"), std::string_view::npos);
  const std::string_view html = ViewerHtmlTemplate();
  EXPECT_NE(html.find("<script src=\"data.js\"></script>"), std::string_view::npos);
  EXPECT_NE(html.find("<script src=\"atlasgs-viewer.js\"></script>"), std::string_view::npos);
  EXPECT_NE(html.find("@TITLE@"), std::string_view::npos);
}

nlohmann::json ReadDataJs(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  const std::string prefix = "window.ATLASGS_VIEWER_DATA = ";
  EXPECT_EQ(s.rfind(prefix, 0), 0u);
  s = s.substr(prefix.size());
  while (!s.empty() && (s.back() == '\n' || s.back() == ';')) s.pop_back();
  return nlohmann::json::parse(s);
}

std::vector<Eigen::Vector3d> Positions(const nlohmann::json& layer) {
  const std::vector<uint8_t> b = DecodeBase64(layer["positions"].get<std::string>());
  std::vector<Eigen::Vector3d> out;
  for (size_t i = 0; i + 12 <= b.size(); i += 12) out.emplace_back(FloatAt(b, i), FloatAt(b, i + 4), FloatAt(b, i + 8));
  return out;
}

TEST(Viewer, PageOfATinyRunHoldsEveryLayer) {
  const fs::path dir = MakeTestDir();
  const fs::path scene = report_testing::TinyRoom(dir / "scene", 9);
  report_testing::ShortRun(scene, dir / "run", "atlasgs", 20, /*eval=*/true);
  MeshExtractionOptions mo;
  mo.tsdf.voxel_size = 0.03;
  const TriangleMesh mesh = ExtractMeshFromRun(dir / "run", mo).mesh;
  ASSERT_GT(mesh.triangles.size(), 2000u);
  WriteMeshPly(dir / "run/mesh.ply", mesh);

  ViewerOptions o;
  o.max_triangles = 1000;  // forces the decimation
  o.max_splats = 500;
  const ViewerSummary s = WriteViewer(dir / "run", dir / "viewer", o);
  EXPECT_EQ(s.index_html, dir / "viewer/index.html");
  EXPECT_EQ(s.source_triangles, mesh.triangles.size());
  EXPECT_LE(s.mesh_triangles, 1000u);
  EXPECT_GT(s.mesh_triangles, 500u);
  EXPECT_EQ(s.cameras, 9u);
  EXPECT_EQ(s.splats, 500u);
  EXPECT_GT(s.source_splats, 500u);

  const nlohmann::json d = ReadDataJs(dir / "viewer/data.js");
  // The mesh: as many positions and colours as vertices, indices within them.
  const nlohmann::json& m = d["mesh"];
  const std::vector<Eigen::Vector3d> v = Positions(m);
  ASSERT_EQ(v.size(), s.mesh_vertices);
  EXPECT_EQ(m["triangles"].get<size_t>(), s.mesh_triangles);
  const std::vector<uint8_t> idx = DecodeBase64(m["indices"].get<std::string>());
  ASSERT_EQ(idx.size(), 12 * s.mesh_triangles);
  uint32_t max_index = 0;
  for (size_t i = 0; i < idx.size(); i += 4) {
    uint32_t k;
    std::memcpy(&k, idx.data() + i, 4);
    max_index = std::max(max_index, k);
  }
  EXPECT_LT(max_index, v.size());
  EXPECT_EQ(DecodeBase64(m["colors"]["rgb"].get<std::string>()).size(), 3 * v.size());
  // Error colours: the report's colour map of each shown vertex's distance to the GT.
  const std::vector<uint8_t> err = DecodeBase64(m["colors"]["error"].get<std::string>());
  ASSERT_EQ(err.size(), 3 * v.size());
  const TriangleMesh gt = ReadMeshPly(scene / "gt/mesh.ply");
  const std::vector<double> dist = DistanceToMesh(v, gt);
  for (size_t i = 0; i < v.size(); i += 97) {
    const Eigen::Vector3f c = ErrorColor(dist[i] / o.error_max);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(err[3 * i + k], 255 * c[k], 1.01) << i;
  }
  EXPECT_EQ(d["error_scale"]["stops"].size(), 17u);
  // The GT beside it, shifted sideways (perpendicular to up).
  ASSERT_TRUE(d.contains("gt"));
  const Eigen::Vector3d up(d["view"]["up"][0], d["view"]["up"][1], d["view"]["up"][2]);
  const Eigen::Vector3d offset(d["gt"]["offset"][0], d["gt"]["offset"][1], d["gt"]["offset"][2]);
  EXPECT_GT(offset.norm(), 0.5);
  EXPECT_LT(std::abs(offset.dot(up)), 1e-9);
  // Splats: 32-byte records; cameras with the held-out split (9 views, every 8th: 2).
  EXPECT_EQ(DecodeBase64(d["splats"]["bytes"].get<std::string>()).size(), 500 * kSplatRecordBytes);
  int test_cameras = 0;
  for (const auto& c : d["cameras"]) test_cameras += c["split"] == "test";
  EXPECT_EQ(test_cameras, 2);
  // The cut takes the ceiling off the synth room (it has one) and lies in the height range.
  const double lo = d["view"]["height_range"][0], hi = d["view"]["height_range"][1], cut = d["view"]["cut_height"];
  EXPECT_LT(lo, cut);
  EXPECT_LT(cut, hi);

  std::ifstream html_in(dir / "viewer/index.html");
  std::stringstream html;
  html << html_in.rdbuf();
  EXPECT_EQ(html.str().find("@TITLE@"), std::string::npos);
  EXPECT_NE(html.str().find("atlasgs viewer: run"), std::string::npos);
  EXPECT_EQ(fs::file_size(dir / "viewer/atlasgs-viewer.js"), ViewerBundleScript().size());

  // Without a mesh and splats the page still shows the cameras; a missing mesh asked for is an error.
  ViewerOptions bare;
  bare.mesh = dir / "nope.ply";
  EXPECT_THROW_WITH(WriteViewer(dir / "run", dir / "v2", bare), "nope.ply: mesh not found");
  fs::remove(dir / "run/mesh.ply");
  bare = {};
  bare.splats = false;
  const ViewerSummary cams_only = WriteViewer(dir / "run", dir / "v3", bare);
  EXPECT_EQ(cams_only.mesh_triangles, 0u);
  EXPECT_EQ(cams_only.cameras, 9u);
  EXPECT_FALSE(ReadDataJs(dir / "v3/data.js").contains("mesh"));
}

TEST(Viewer, BadInputNamesTheFile) {
  const fs::path dir = MakeTestDir();
  EXPECT_THROW_WITH(WriteViewer(dir / "nope", dir / "out"), "config.json");
  ViewerOptions o;
  o.max_triangles = 10;
  EXPECT_THROW_WITH(o.Validate(), "--max-triangles must be >= 100");
}

}  // namespace
}  // namespace atlasgs
