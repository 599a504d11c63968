#include "atlasgs/viewer/viewer_page.h"

#include <open3d/geometry/TriangleMesh.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "atlasgs/mesh/open3d_mesh.h"
#include "atlasgs/report/html_report.h"
#include "atlasgs/report/mesh_render.h"
#include "atlasgs/report/splat_ply.h"
#include "atlasgs/report/svg_chart.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/viewer/splat_records.h"
#include "atlasgs/viewer/viewer_assets.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;
namespace {

template <typename T>
std::string Base64Of(const std::vector<T>& values) {
  std::vector<uint8_t> bytes(values.size() * sizeof(T));
  if (!bytes.empty()) std::memcpy(bytes.data(), values.data(), bytes.size());
  return Base64(bytes);
}

std::vector<uint8_t> ColorBytes(const std::vector<Eigen::Vector3f>& colors) {
  std::vector<uint8_t> out;
  out.reserve(3 * colors.size());
  for (const auto& c : colors)
    for (int k = 0; k < 3; ++k) out.push_back(uint8_t(std::clamp(std::lround(c[k] * 255.0f), 0L, 255L)));
  return out;
}

// Quadric decimation keeps the shape; Open3D carries the vertex colours along (each merged vertex
// takes the mean of the two it replaces).
TriangleMesh Decimated(const TriangleMesh& mesh, size_t max_triangles) {
  if (mesh.triangles.size() <= max_triangles) return mesh;
  auto o3d = ToOpen3D(mesh);
  auto simplified = o3d->SimplifyQuadricDecimation(int(max_triangles), std::numeric_limits<double>::infinity(), 1.0);
  simplified->RemoveUnreferencedVertices();
  return FromOpen3D(*simplified);
}

nlohmann::json MeshLayer(const TriangleMesh& mesh) {
  std::vector<float> positions;
  positions.reserve(3 * mesh.vertices.size());
  for (const auto& v : mesh.vertices)
    for (int k = 0; k < 3; ++k) positions.push_back(float(v[k]));
  std::vector<uint32_t> indices;
  indices.reserve(3 * mesh.triangles.size());
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) indices.push_back(uint32_t(t[k]));
  nlohmann::json j;
  j["vertices"] = mesh.vertices.size();
  j["triangles"] = mesh.triangles.size();
  j["positions"] = Base64Of(positions);
  j["indices"] = Base64Of(indices);
  j["colors"] = nlohmann::json::object();
  if (!mesh.vertex_colors.empty()) {
    std::vector<Eigen::Vector3f> rgb;
    for (const auto& c : mesh.vertex_colors) rgb.push_back(c.cast<float>());
    j["colors"]["rgb"] = Base64(ColorBytes(rgb));
  }
  return j;
}

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

void ViewerOptions::Validate() const {
  ATLASGS_CHECK(max_triangles >= 100, "view: --max-triangles must be >= 100, got ", max_triangles);
  ATLASGS_CHECK(error_max > 0 && std::isfinite(error_max), "view: --error-max must be > 0, got ", error_max);
}

ViewerSummary WriteViewer(const fs::path& run_dir, const fs::path& out_dir, const ViewerOptions& options) {
  options.Validate();
  const auto t_start = std::chrono::steady_clock::now();
  const TrainRunOptions run = LoadRunConfig(run_dir);
  const fs::path scene = options.scene.empty() ? run.scene : options.scene;
  ATLASGS_CHECK(fs::exists(scene), scene.string(), ": scene folder not found (pass --scene)");
  const fs::path mesh_path = options.mesh.empty() ? run_dir / "mesh.ply" : options.mesh;
  ATLASGS_CHECK(options.mesh.empty() || fs::exists(mesh_path), mesh_path.string(), ": mesh not found");
  const fs::path gt_path = options.gt_mesh.empty() ? scene / "gt" / "mesh.ply" : options.gt_mesh;
  ATLASGS_CHECK(options.gt_mesh.empty() || fs::exists(gt_path), gt_path.string(), ": GT mesh not found");
  // The cameras at the run's resolution and its train / test split; the model is read once, by
  // SplatsFromRun below (no trainer is needed for the page).
  DatasetOptions dopt;
  dopt.resolution = run.train.resolution;
  dopt.load_priors = false;
  const Dataset ds = LoadDataset(scene, dopt);
  std::vector<int> train_views, test_views;
  SplitViews(int(ds.frames.size()), run.train.eval, run.train.llffhold, &train_views, &test_views);

  ViewerSummary summary;
  nlohmann::json data;
  data["title"] = run_dir.filename().empty() ? run_dir.parent_path().filename().string() : run_dir.filename().string();
  data["run"] = fs::absolute(run_dir).lexically_normal().string();

  // --- cameras ----------------------------------------------------------------------------------
  nlohmann::json cameras = nlohmann::json::array();
  auto add_cameras = [&](const std::vector<int>& views, const char* split) {
    for (int v : views) {
      const Camera& c = ds.frames[v].camera;
      const Eigen::Matrix3d world_from_cam = c.cam_from_world.rotation.transpose();
      const Eigen::Vector3d centre = -world_from_cam * c.cam_from_world.translation;
      nlohmann::json r = nlohmann::json::array();
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) r.push_back(world_from_cam(i, k));
      cameras.push_back({{"name", ds.frames[v].stem}, {"split", split}, {"centre", Vec(centre)}, {"world_from_cam", r},
                         {"fx", c.intrinsics.fx}, {"fy", c.intrinsics.fy}, {"cx", c.intrinsics.cx},
                         {"cy", c.intrinsics.cy}, {"width", c.intrinsics.width}, {"height", c.intrinsics.height}});
    }
  };
  add_cameras(train_views, "train");
  add_cameras(test_views, "test");
  summary.cameras = cameras.size();
  data["cameras"] = cameras;

  // --- mesh, its error against the GT, the GT -------------------------------------------------------
  std::vector<Eigen::Vector3d> extent_points;  // what the overview and the cut range cover
  // Up and the floor and ceiling: the run's learned structure (structure.txt) where it has one,
  // else the dataset's estimate, else the cameras' mean up without planes.
  AtlantaStructure structure;
  bool has_structure = true;
  if (fs::exists(run_dir / "structure.txt"))
    structure = ReadStructureFile(run_dir / "structure.txt");
  else if (ds.structure)
    structure = *ds.structure;
  else
    has_structure = false;
  const Eigen::Vector3d up = has_structure ? structure.gravity_normal.normalized() : SceneUp(ds);
  const Eigen::Vector3d forward = MeanViewDirection(ds);
  TriangleMesh mesh;
  const bool has_mesh = fs::exists(mesh_path);
  if (has_mesh) {
    const TriangleMesh source = ReadMeshPly(mesh_path);
    summary.source_vertices = source.vertices.size();
    summary.source_triangles = source.triangles.size();
    mesh = Decimated(source, options.max_triangles);
    summary.mesh_vertices = mesh.vertices.size();
    summary.mesh_triangles = mesh.triangles.size();
    data["mesh"] = MeshLayer(mesh);
    data["mesh"]["source_vertices"] = summary.source_vertices;
    data["mesh"]["source_triangles"] = summary.source_triangles;
    data["mesh"]["file"] = mesh_path.string();
    extent_points = mesh.vertices;
  }
  const bool has_gt = has_mesh && !mesh.vertices.empty() && fs::exists(gt_path);
  TriangleMesh gt;
  if (has_gt) {
    gt = ReadMeshPly(gt_path);
    const std::vector<double> d = DistanceToMesh(mesh.vertices, gt);
    std::vector<Eigen::Vector3f> colors;
    size_t within = 0;
    for (double v : d) {
      colors.push_back(ErrorColor(v / options.error_max));
      summary.mean_error_cm += 100 * v / d.size();
      within += v < options.error_max;
    }
    summary.within_error_max = double(within) / d.size();
    data["mesh"]["colors"]["error"] = Base64(ColorBytes(colors));
    nlohmann::json stops = nlohmann::json::array();
    for (int i = 0; i <= 16; ++i) {
      const Eigen::Vector3f c = ErrorColor(i / 16.0);
      stops.push_back({i / 16.0, std::lround(255 * c[0]), std::lround(255 * c[1]), std::lround(255 * c[2])});
    }
    char label[64];
    std::snprintf(label, sizeof(label), "%.1f cm", 100 * options.error_max);
    data["error_scale"] = {{"max_m", options.error_max}, {"max_label", label}, {"stops", stops},
                           {"mean_cm", summary.mean_error_cm}, {"within_max", summary.within_error_max},
                           {"gt_file", gt_path.string()}};
    gt.vertex_colors.clear();
    gt = Decimated(gt, options.max_triangles);
    summary.gt_triangles = gt.triangles.size();
  }

  // --- splats ---------------------------------------------------------------------------------------
  SplatCloud splats;
  if (options.splats) {
    splats = SplatsFromRun(run_dir);
    summary.source_splats = splats.size();
    const SplatRecords records = EncodeSplatRecords(splats, options.max_splats);
    summary.splats = records.count;
    if (records.count > 0)
      data["splats"] = {{"count", records.count}, {"source_count", splats.size()},
                        {"invisible", records.invisible}, {"over_budget", records.over_budget},
                        {"bytes", Base64(records.bytes)}};
    if (extent_points.empty())
      for (const auto& p : splats.positions) extent_points.push_back(p.cast<double>());
  }
  if (extent_points.empty())
    for (const auto& c : cameras) extent_points.emplace_back(c["centre"][0], c["centre"][1], c["centre"][2]);
  ATLASGS_CHECK(!extent_points.empty(), run_dir.string(), ": nothing to show (no mesh, no splats, no cameras)");

  // --- the opening view, the cut along gravity --------------------------------------------------------
  const OverviewPose o = MeshOverview(extent_points, up, forward);
  std::vector<double> heights;
  for (const auto& p : extent_points) heights.push_back(up.dot(p));
  std::sort(heights.begin(), heights.end());
  // Splats and far outliers reach far: the cut's range is the 0.5 - 99.5 % of the heights.
  const double h_lo = heights[size_t(0.005 * (heights.size() - 1))];
  const double h_hi = heights[size_t(0.995 * (heights.size() - 1))];
  const double margin = 0.02 * std::max(1e-3, h_hi - h_lo);
  // Indoors the opening cut takes the ceiling off (the tenth of the room below it); elsewhere none.
  double cut = h_hi + margin;
  if (has_structure && structure.has_ceiling) {
    const double floor = structure.floor_offset, ceiling = structure.ceiling_offset;
    if (ceiling > floor) cut = std::clamp(ceiling - 0.1 * (ceiling - floor), h_lo, h_hi + margin);
  }
  if (has_gt) {
    // Beside the prediction, to the right as the overview sees it.
    Eigen::Vector3d right = (o.target - o.eye).cross(up);
    right = right.norm() > 1e-9 ? right.normalized() : up.unitOrthogonal();
    double lo = 1e300, hi = -1e300;
    for (const auto& v : mesh.vertices) lo = std::min(lo, right.dot(v)), hi = std::max(hi, right.dot(v));
    data["gt"] = MeshLayer(gt);
    data["gt"]["offset"] = Vec(1.1 * (hi - lo) * right);
  }
  data["view"] = {{"up", Vec(o.up)},
                  {"eye", Vec(o.eye)},
                  {"target", Vec(o.target)},
                  {"fov_deg", o.fov_rad * 180 / M_PI},
                  {"near", 0.002 * o.radius},
                  {"far", 40 * o.radius},
                  {"frustum_size", 0.05 * o.radius},
                  {"height_range", {h_lo - margin, h_hi + margin}},
                  {"cut_height", cut}};
  char text[256];
  std::snprintf(text, sizeof(text), "mesh %zu vertices, %zu triangles (of %zu / %zu); %zu splats (of %zu); %zu cameras",
                summary.mesh_vertices, summary.mesh_triangles, summary.source_vertices, summary.source_triangles,
                summary.splats, summary.source_splats, summary.cameras);
  data["summary"] = text;

  // --- files ----------------------------------------------------------------------------------------
  CreateFolders(out_dir);
  auto write = [&](const fs::path& path, std::string_view text) {
    WriteFileBytesAtomic(path, std::vector<uint8_t>(text.begin(), text.end()));
  };
  const std::string data_js = "window.ATLASGS_VIEWER_DATA = " + data.dump() + ";\n";
  summary.data_bytes = data_js.size();
  write(out_dir / "data.js", data_js);
  write(out_dir / "atlasgs-viewer.js", ViewerBundleScript());
  std::string html(ViewerHtmlTemplate());
  const std::string title = HtmlEscape(data["title"].get<std::string>());
  for (size_t at; (at = html.find("@TITLE@")) != std::string::npos;) html.replace(at, 7, title);
  summary.index_html = out_dir / "index.html";
  write(summary.index_html, html);
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return summary;
}

}  // namespace atlasgs
