#include "atlasgs/report/html_report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "atlasgs/report/mesh_render.h"
#include "atlasgs/report/svg_chart.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/losses.h"
#include "atlasgs/train/render_views.h"
#include "atlasgs/train/trainer.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/colormap.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;
namespace {

std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

// Indices 0..n-1, `count` of them spread evenly (all when count >= n).
std::vector<int> Spread(int n, int count) {
  std::vector<int> out;
  if (count >= n) {
    for (int i = 0; i < n; ++i) out.push_back(i);
    return out;
  }
  for (int i = 0; i < count; ++i) out.push_back(int((i + 0.5) * n / count));
  return out;
}

struct LogCurves {
  std::vector<double> it, loss, psnr;
  std::map<std::string, std::vector<double>> terms;  // NaN where a term was not logged
};

LogCurves ReadLog(const fs::path& path) {
  LogCurves c;
  std::ifstream in(path);
  if (!in.good()) return c;
  std::string line;
  while (std::getline(in, line)) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.contains("iteration")) continue;  // a torn last line of a killed run
    const size_t row = c.it.size();
    c.it.push_back(j["iteration"].get<double>());
    c.loss.push_back(j.value("loss", NAN));
    c.psnr.push_back(j.value("psnr", NAN));
    if (j.contains("terms"))
      for (const auto& [name, v] : j["terms"].items()) {
        auto& col = c.terms[name];
        col.resize(row, NAN);
        col.push_back(v.is_number() ? v.get<double>() : NAN);
      }
    for (auto& [name, col] : c.terms) col.resize(row + 1, NAN);
  }
  return c;
}

Intrinsics ResizedToWidth(const Intrinsics& k, int width) {
  const int height = std::max(1, int(std::lround(double(k.height) * width / k.width)));
  return k.Resized(width, height);
}

std::string Img(const ImageU8& img, const std::string& alt, int* count) {
  ++*count;
  return "<img src=\"" + PngDataUri(img) + "\" alt=\"" + HtmlEscape(alt) + "\" title=\"" + HtmlEscape(alt) + "\">";
}

void AppendMetricRow(std::ostringstream& h, const std::string& name, const std::string& value) {
  h << "<tr><td>" << HtmlEscape(name) << "</td><td>" << HtmlEscape(value) << "</td></tr>\n";
}

}  // namespace

void ReportOptions::Validate() const {
  ATLASGS_CHECK(num_views >= 0, "report: num_views must be >= 0");
  ATLASGS_CHECK(max_metric_views >= 0, "report: max_metric_views must be >= 0");
  ATLASGS_CHECK(mesh_views >= 0, "report: mesh_views must be >= 0");
  ATLASGS_CHECK(mesh_image_width >= 16, "report: mesh_image_width must be >= 16");
  ATLASGS_CHECK(error_max > 0, "report: error_max must be > 0");
}

std::string Base64(const std::vector<uint8_t>& b) {
  static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((b.size() + 2) / 3 * 4);
  for (size_t i = 0; i < b.size(); i += 3) {
    const uint32_t v = uint32_t(b[i]) << 16 | (i + 1 < b.size() ? uint32_t(b[i + 1]) << 8 : 0) |
                       (i + 2 < b.size() ? uint32_t(b[i + 2]) : 0);
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += i + 1 < b.size() ? kAlphabet[v >> 6 & 63] : '=';
    out += i + 2 < b.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

std::string PngDataUri(const ImageU8& image) { return "data:image/png;base64," + Base64(EncodePng(image)); }

ReportSummary WriteReport(const fs::path& run_dir, const ReportOptions& options) {
  options.Validate();
  const auto t_start = std::chrono::steady_clock::now();
  const TrainRunOptions run = LoadRunConfig(run_dir);
  const fs::path scene = options.scene.empty() ? run.scene : options.scene;
  ATLASGS_CHECK(fs::exists(scene), scene.string(), ": scene folder not found (pass --scene)");
  ReportSummary summary;
  summary.path = options.output.empty() ? run_dir / "report.html" : options.output;
  int images = 0;

  // --- views: image metrics and side-by-side maps --------------------------------------------
  const TrainedRun opened = OpenTrainedRun(run_dir, /*load_priors=*/false, scene);
  const Dataset& ds = *opened.dataset;
  const Trainer& trainer = *opened.trainer;
  summary.split = trainer.test_views().empty() ? "train" : "test";
  const std::vector<int>& split_views = summary.split == "test" ? trainer.test_views() : trainer.train_views();
  const std::vector<int> metric_idx = Spread(int(split_views.size()), options.max_metric_views > 0 ? options.max_metric_views : int(split_views.size()));
  const std::vector<int> shown_idx = Spread(int(metric_idx.size()), options.num_views);
  std::ostringstream views_html;
  nlohmann::json per_view = nlohmann::json::array();
  {
    torch::NoGradGuard no_grad;
    size_t next_shown = 0;
    for (size_t i = 0; i < metric_idx.size(); ++i) {
      const Frame& f = ds.frames[split_views[metric_idx[i]]];
      const ViewMaps m = RenderTrainedView(trainer, f);
      const double psnr = Psnr(m.color, f.Image());
      const double ssim = Ssim(m.color.clamp(0, 1), f.Image()).item<double>();
      summary.mean_psnr += psnr / metric_idx.size();
      summary.mean_ssim += ssim / metric_idx.size();
      per_view.push_back({{"name", f.name}, {"psnr", psnr}, {"ssim", ssim}});
      if (next_shown < shown_idx.size() && shown_idx[next_shown] == int(i)) {
        ++next_shown;
        views_html << "<div class=\"view\"><h3>" << HtmlEscape(f.name) << ": PSNR " << Fmt("%.2f", psnr)
                   << " dB, SSIM " << Fmt("%.4f", ssim) << "</h3><div class=\"row\">";
        const std::pair<const char*, ImageU8> maps[] = {
            {"GT RGB", RgbToImage(f.Image())}, {"render", RgbToImage(m.color)}, {"depth", DepthToImage(m.depth)},
            {"normal", NormalToImage(m.normal)}, {"semantics", SemanticsToImage(m.semantics)}};
        for (const auto& [label, img] : maps)
          views_html << "<figure>" << Img(img, std::string(label) + " " + f.name, &images) << "<figcaption>" << label
                     << "</figcaption></figure>";
        views_html << "</div></div>\n";
      }
    }
  }
  summary.metric_views = int(metric_idx.size());

  // --- mesh metrics ---------------------------------------------------------------------------
  const fs::path eval_json = options.eval_json.empty() ? run_dir / "metrics.json" : options.eval_json;
  ATLASGS_CHECK(options.eval_json.empty() || fs::exists(eval_json), eval_json.string(), ": eval metrics not found");
  nlohmann::json mesh_metrics;
  if (fs::exists(eval_json)) {
    std::ifstream in(eval_json);
    mesh_metrics = nlohmann::json::parse(in, nullptr, false);
    ATLASGS_CHECK(!mesh_metrics.is_discarded() && mesh_metrics.contains("fscore"), eval_json.string(),
                  ": not a metrics.json written by `atlasgs eval`");
    summary.has_mesh_metrics = true;
  }

  // --- mesh renders ---------------------------------------------------------------------------
  const fs::path mesh_path = options.mesh.empty() ? run_dir / "mesh.ply" : options.mesh;
  ATLASGS_CHECK(options.mesh.empty() || fs::exists(mesh_path), mesh_path.string(), ": mesh not found");
  const fs::path gt_path = options.gt_mesh.empty() ? scene / "gt" / "mesh.ply" : options.gt_mesh;
  ATLASGS_CHECK(options.gt_mesh.empty() || fs::exists(gt_path), gt_path.string(), ": GT mesh not found");
  std::ostringstream mesh_html;
  if (fs::exists(mesh_path)) {
    summary.has_mesh = true;
    const TriangleMesh mesh = ReadMeshPly(mesh_path);
    std::vector<Eigen::Vector3f> colors;
    if (fs::exists(gt_path) && !mesh.vertices.empty()) {
      summary.has_gt = true;
      const TriangleMesh gt = ReadMeshPly(gt_path);
      std::vector<double> d = DistanceToMesh(mesh.vertices, gt);
      for (double v : d) colors.push_back(ErrorColor(v / options.error_max));
      std::vector<double> sorted = d;
      std::sort(sorted.begin(), sorted.end());
      double mean = 0;
      size_t within = 0;
      for (double v : d) mean += v / d.size(), within += v < options.error_max;
      mesh_html << "<p>Colour = distance of each predicted vertex to the GT mesh (" << HtmlEscape(gt_path.string())
                << "): mean " << Fmt("%.2f", 100 * mean) << " cm, median " << Fmt("%.2f", 100 * sorted[d.size() / 2])
                << " cm, " << Fmt("%.1f", 100.0 * within / d.size()) << " % of vertices within "
                << Fmt("%.1f", 100 * options.error_max) << " cm (the scale saturates there).</p>\n"
                << ColorBarSvg(ErrorColor, 100 * options.error_max, "cm");
    } else {
      for (const auto& c : mesh.vertex_colors) colors.push_back(c.cast<float>());
      mesh_html << "<p>No GT mesh (" << HtmlEscape(gt_path.string()) << "): vertex colours.</p>\n";
    }
    mesh_html << "<p>" << mesh.vertices.size() << " vertices, " << mesh.triangles.size() << " triangles ("
              << HtmlEscape(mesh_path.string()) << ").</p><div class=\"row\">";
    const Eigen::Vector3d up = SceneUp(ds);
    std::vector<Camera> cams;
    for (int i : Spread(int(trainer.train_views().size()), options.mesh_views)) {
      const Camera& c = ds.frames[trainer.train_views()[i]].camera;
      cams.push_back({ResizedToWidth(c.intrinsics, options.mesh_image_width), c.cam_from_world});
    }
    if (!mesh.vertices.empty()) {
      // Back faces culled in the overview so that the near walls and the ceiling (facing into the
      // room) do not hide the inside.
      const OverviewPose o = MeshOverview(mesh.vertices, up, MeanViewDirection(ds));
      Intrinsics k;
      k.width = options.mesh_image_width;
      k.height = options.mesh_image_width * 3 / 4;
      k.fx = k.fy = k.width / (2 * std::tan(o.fov_rad / 2));
      k.cx = k.width / 2.0, k.cy = k.height / 2.0;
      cams.push_back(LookAt(o.eye, o.target, o.up, k));
    }
    for (size_t i = 0; i < cams.size(); ++i) {
      MeshRenderOptions ro;
      const bool overview = i + 1 == cams.size();
      ro.cull_back_faces = overview;
      const MeshRender r = RenderMesh(mesh, colors, cams[i], ro);
      const std::string label = overview ? "overview (back faces culled)" : "training camera " + std::to_string(i + 1);
      mesh_html << "<figure>" << Img(r.image, "mesh " + label, &images) << "<figcaption>" << HtmlEscape(label)
                << "</figcaption></figure>";
    }
    mesh_html << "</div>\n";
  } else {
    mesh_html << "<p>No mesh at " << HtmlEscape(mesh_path.string()) << " (run <code>atlasgs mesh</code>).</p>\n";
  }

  // --- curves ---------------------------------------------------------------------------------
  const LogCurves curves = ReadLog(run_dir / "log.jsonl");
  std::vector<ChartSeries> loss_series = {{"total", curves.it, curves.loss}};
  for (const auto& [name, col] : curves.terms) loss_series.push_back({name, curves.it, col});
  ChartOptions lo;
  lo.title = "Loss";
  lo.x_label = "iteration";
  lo.y_label = "loss";
  lo.log_y = true;
  ChartOptions po;
  po.title = "Training PSNR (the step's view)";
  po.x_label = "iteration";
  po.y_label = "PSNR [dB]";

  // --- assemble -------------------------------------------------------------------------------
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>atlasgs report: " << HtmlEscape(run_dir.string())
    << "</title>\n<style>body{font-family:sans-serif;margin:20px;max-width:1400px}table{border-collapse:collapse}"
       "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}td:first-child{text-align:left}"
       ".row{display:flex;flex-wrap:wrap;gap:6px}figure{margin:0}figcaption{font-size:12px;text-align:center}"
       "img{max-width:320px;image-rendering:pixelated}h3{font-size:14px;margin:10px 0 4px}</style></head><body>\n";
  h << "<h1>atlasgs report</h1>\n";
  // The interactive viewer of `atlasgs view`, when its default folder is there; the report stands
  // on its own without it.
  const fs::path viewer = run_dir / "viewer" / "index.html";
  if (fs::exists(viewer)) {
    const fs::path link = fs::relative(fs::absolute(viewer), fs::absolute(summary.path).parent_path());
    h << "<p id=\"viewer-link\">Turn the mesh, the splats and the cameras around: <a href=\"" << HtmlEscape(link.string())
      << "\">interactive viewer</a> (<code>atlasgs view</code>).</p>\n";
    summary.has_viewer = true;
  }
  h << "<section id=\"run\"><h2>Run</h2><table>\n";
  AppendMetricRow(h, "run", run_dir.string());
  AppendMetricRow(h, "scene", scene.string());
  AppendMetricRow(h, "model", run.train.model);
  AppendMetricRow(h, "preset", run.train.preset);
  AppendMetricRow(h, "iteration", std::to_string(trainer.iteration()) + " / " + std::to_string(run.train.iterations));
  AppendMetricRow(h, trainer.model().Kind() == "2dgs" ? "surfels" : "anchors",
                  std::to_string(trainer.model().NumPrimitives()));
  AppendMetricRow(h, "views", std::to_string(trainer.train_views().size()) + " train, " +
                                  std::to_string(trainer.test_views().size()) + " test");
  if (!curves.it.empty()) {
    std::ifstream in(run_dir / "log.jsonl");
    std::string line, last;
    while (std::getline(in, line))
      if (!line.empty()) last = line;
    const nlohmann::json j = nlohmann::json::parse(last, nullptr, false);
    if (!j.is_discarded() && j.contains("time")) AppendMetricRow(h, "training loop time", Fmt("%.1f s", j["time"].get<double>()));
  }
  h << "</table></section>\n<section id=\"metrics\"><h2>Metrics</h2><table>\n<tr><th>metric</th><th>value</th></tr>\n";
  AppendMetricRow(h, "PSNR (" + summary.split + ", " + std::to_string(summary.metric_views) + " views)",
                  Fmt("%.2f dB", summary.mean_psnr));
  AppendMetricRow(h, "SSIM (" + summary.split + ")", Fmt("%.4f", summary.mean_ssim));
  if (summary.has_mesh_metrics) {
    const auto& m = mesh_metrics;
    auto cm = [&](const char* key) { return m.contains(key) ? Fmt("%.2f cm", 100 * m[key].get<double>()) : "-"; };
    auto pct = [&](const char* key) { return m.contains(key) ? Fmt("%.2f %%", 100 * m[key].get<double>()) : "-"; };
    AppendMetricRow(h, "protocol", m.value("protocol", "?") + ", threshold " + Fmt("%.1f cm", 100 * m.value("threshold", 0.0)));
    AppendMetricRow(h, "Accuracy", cm("accuracy"));
    AppendMetricRow(h, "Completeness", cm("completeness"));
    AppendMetricRow(h, "Chamfer", cm("chamfer"));
    AppendMetricRow(h, "Precision", pct("precision"));
    AppendMetricRow(h, "Recall", pct("recall"));
    AppendMetricRow(h, "F-score", pct("fscore"));
    if (m.contains("normal_consistency")) AppendMetricRow(h, "Normal consistency", pct("normal_consistency"));
  } else {
    AppendMetricRow(h, "mesh metrics", "none (" + eval_json.string() + " not found; run atlasgs eval)");
  }
  h << "</table></section>\n<section id=\"curves\"><h2>Training curves</h2><div class=\"row\">\n"
    << LineChartSvg(loss_series, lo) << LineChartSvg({{"psnr", curves.it, curves.psnr}}, po) << "</div></section>\n";
  h << "<section id=\"views\"><h2>Views (" << summary.split << ")</h2>\n" << views_html.str() << "</section>\n";
  h << "<section id=\"mesh\"><h2>Mesh</h2>\n" << mesh_html.str() << "</section>\n</body></html>\n";

  WriteTextFileDurable(summary.path, h.str());
  summary.images = images;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return summary;
}

}  // namespace atlasgs
