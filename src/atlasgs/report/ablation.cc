#include "atlasgs/report/ablation.h"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "atlasgs/eval/labels.h"
#include "atlasgs/eval/protocol.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;
namespace {

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

void WriteJsonAtomic(const fs::path& path, const nlohmann::json& j) { WriteTextFileDurable(path, j.dump(2) + "\n"); }

std::string Cell(const nlohmann::json& m, const char* key, double scale, const char* format) {
  if (!m.is_object() || !m.contains(key) || !m[key].is_number()) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), format, scale * m[key].get<double>());
  return buf;
}

// A per-class cell: "-" for a row without per-class metrics, "n/a" for a class without GT points.
std::string ClassCell(const nlohmann::json& metrics, const char* cls, const char* key) {
  if (!metrics.is_object() || !metrics.contains("per_class") || !metrics["per_class"].is_object()) return "-";
  const nlohmann::json& c = metrics["per_class"].value(cls, nlohmann::json());
  if (!c.is_object() || !c.contains(key)) return "-";
  return c[key].is_null() ? "n/a" : Cell(c, key, 100, "%.2f");
}

bool HasPerClass(const nlohmann::json& record) {
  const nlohmann::json m = record.value("metrics", nlohmann::json());
  return m.is_object() && m.contains("per_class") && m["per_class"].is_object();
}

TrainOptions RowOptions(const AblationOptions& o, const AblationRow& row) {
  TrainOptions t = PresetOptions(o.preset);
  for (const auto& s : o.settings) ApplySetting(t, s);
  for (const auto& s : row.settings) ApplySetting(t, s);
  t.Validate();
  return t;
}

}  // namespace

std::vector<AblationRow> DefaultAblationRows() {
  return {
      // The wall planes (structure.wall_planes*, beyond the reference) are Atlanta terms too: off in
      // every row but `full`, so that the rows before it are the reference's.
      {"2dgs", {"model=2dgs", "structure.l3d=false", "structure.l2d=false", "structure.wall_planes=false",
                "structure.wall_planes_2d=false"}, "explicit 2DGS surfels with priors, no Atlanta losses"},
      {"structured", {"structure.l3d=false", "structure.l2d=false", "structure.wall_planes=false",
                      "structure.wall_planes_2d=false"}, "anchors + priors, no Atlanta losses"},
      {"+l3d", {"structure.l2d=false", "structure.wall_planes=false", "structure.wall_planes_2d=false"},
       "structured + L3D"},
      {"full", {}, "AtlasGS (L3D + L2D, and the preset's wall planes)"},
  };
}

void AblationOptions::Validate() const {
  mesh.Validate();
  const auto defaults = DefaultAblationRows();
  for (const auto& r : rows) {
    bool known = false;
    for (const auto& d : defaults) known |= d.name == r;
    ATLASGS_CHECK(known, "unknown ablation row '", r, "' (choose 2dgs, structured, +l3d, full)");
  }
  if (!protocol.empty()) GetProtocol(protocol);
}

std::string ProtocolForScene(const fs::path& scene) {
  const fs::path info = scene / "gt" / "scene.json";
  if (fs::exists(info)) {
    std::ifstream in(info);
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (!j.is_discarded() && j.value("scene", "") == "street") return "street";
  }
  return "replica";
}

// A finished row's record (row.json).
nlohmann::json ReadRowRecord(const fs::path& path) {
  std::ifstream in(path);
  nlohmann::json record = nlohmann::json::parse(in, nullptr, false);
  ATLASGS_CHECK(!record.is_discarded(), path.string(), ": malformed (delete the row folder to redo it)");
  return record;
}

// Whether a row record's metrics come from `protocol` with its sample count, against this GT mesh
// (told by its vertex and triangle counts): otherwise the row must be evaluated again (or left out of
// the table), so that one table never mixes protocols or GT meshes.
bool EvaluatedWith(const nlohmann::json& record, const ProtocolSpec& protocol, const TriangleMesh& gt) {
  const auto metrics = record.find("metrics");
  const auto name = record.find("protocol");
  if (metrics == record.end() || !metrics->is_object() || name == record.end() || *name != protocol.name) return false;
  return metrics->value("settings", nlohmann::json::object()).value("surface_samples", size_t(0)) ==
             protocol.surface_samples &&
         metrics->value("gt_vertices", size_t(0)) == gt.vertices.size() &&
         metrics->value("gt_triangles", size_t(0)) == gt.triangles.size();
}

std::string AblationMarkdown(const std::vector<nlohmann::json>& records) {
  std::ostringstream md;
  md << "| row | settings | iterations | CD [cm] | F-score [%] | Acc [cm] | Comp [cm] | Prec [%] | Recall [%] | NC [%] "
        "| train [s] | mesh [s] | eval [s] | total [s] |\n"
     << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& r : records) {
    const nlohmann::json m = r.value("metrics", nlohmann::json());
    std::string settings;
    for (const auto& s : r.value("settings", std::vector<std::string>{})) settings += (settings.empty() ? "" : " ") + s;
    md << "| " << r.value("row", "?") << " | " << (settings.empty() ? "-" : settings) << " | "
       << r.value("iteration", 0) << " | " << Cell(m, "chamfer", 100, "%.2f") << " | " << Cell(m, "fscore", 100, "%.2f")
       << " | " << Cell(m, "accuracy", 100, "%.2f") << " | " << Cell(m, "completeness", 100, "%.2f") << " | "
       << Cell(m, "precision", 100, "%.2f") << " | " << Cell(m, "recall", 100, "%.2f") << " | "
       << Cell(m, "normal_consistency", 100, "%.2f") << " | " << Cell(r, "train_seconds", 1, "%.0f") << " | "
       << Cell(r, "mesh_seconds", 1, "%.0f") << " | " << Cell(r, "eval_seconds", 1, "%.0f") << " | "
       << Cell(r, "total_seconds", 1, "%.0f") << " |\n";
  }
  bool any_classes = false;
  for (const auto& r : records) any_classes |= HasPerClass(r);
  if (!any_classes) return md.str();
  md << "\nPer class (GT face labels; a predicted point has the class of its nearest GT point; P / R / F in %):\n\n| row |";
  for (const char* c : kSemanticClassNames) md << " " << c << " P | " << c << " R | " << c << " F |";
  md << "\n|---|";
  for (int c = 0; c < kNumSemanticClasses; ++c) md << "---:|---:|---:|";
  md << "\n";
  for (const auto& r : records) {
    const nlohmann::json m = r.value("metrics", nlohmann::json());
    md << "| " << r.value("row", "?") << " |";
    for (const char* c : kSemanticClassNames)
      md << " " << ClassCell(m, c, "precision") << " | " << ClassCell(m, c, "recall") << " | " << ClassCell(m, c, "fscore")
         << " |";
    md << "\n";
  }
  return md.str();
}

AblationResult RunAblation(const fs::path& scene, const fs::path& out_dir, const AblationOptions& options,
                           const std::function<void(const std::string&, const StepReport&)>& progress,
                           const std::atomic<bool>* stop) {
  options.Validate();
  ATLASGS_CHECK(fs::exists(scene), scene.string(), ": scene folder not found");
  std::vector<AblationRow> rows;
  for (const auto& d : DefaultAblationRows())
    if (options.rows.empty()) rows.push_back(d);
  for (const auto& name : options.rows)
    for (const auto& d : DefaultAblationRows())
      if (d.name == name) rows.push_back(d);
  // Every row's options are checked before anything is trained (an unknown key fails at once).
  std::vector<TrainOptions> row_options;
  for (const auto& r : rows) row_options.push_back(RowOptions(options, r));

  const fs::path gt_path = options.gt_mesh.empty() ? scene / "gt" / "mesh.ply" : options.gt_mesh;
  ATLASGS_CHECK(options.gt_mesh.empty() || fs::exists(gt_path), gt_path.string(), ": GT mesh not found");
  const bool has_gt = fs::exists(gt_path);
  ProtocolSpec protocol = GetProtocol(options.protocol.empty() ? ProtocolForScene(scene) : options.protocol);
  if (options.samples >= 0) protocol.surface_samples = size_t(options.samples);
  if (!has_gt) LogWarning(gt_path.string(), " not found: ablation rows are trained and meshed, not evaluated");
  CreateFolders(out_dir);

  std::vector<Camera> cameras;  // for the protocols that cull with the scene's poses
  if (has_gt && (protocol.refuse_cull || protocol.frustum_cull || protocol.gt_visible_cull)) {
    DatasetOptions dopt;
    dopt.load_images = false;
    dopt.load_priors = false;
    for (const Frame& f : LoadDataset(scene, dopt).frames) cameras.push_back(f.camera);
  }
  const TriangleMesh gt = has_gt ? ReadMeshPly(gt_path) : TriangleMesh{};
  // Per-class metrics when the scene ships labels for this GT (<scene>/gt/mesh_labels.npy).
  const GtLabels labels = has_gt ? ResolveGtLabels({}, scene, gt_path, gt.triangles.size()) : GtLabels{};
  if (!labels.note.empty()) LogInfo("ablation: ", labels.note);
  auto evaluate = [&](const fs::path& dir, const TriangleMesh& mesh, const std::string& row) {
    const EvalReport er = EvaluateMesh(mesh, gt, protocol, cameras, {}, labels.faces);
    nlohmann::json metrics = ToJson(er);
    metrics["mesh"] = (dir / "mesh.ply").string();
    metrics["gt"] = gt_path.string();
    WriteJsonAtomic(dir / "metrics.json", metrics);
    LogInfo("ablation row ", row, ":\n", FormatTable(er));
    return metrics;
  };

  AblationResult result;
  std::vector<nlohmann::json> records;
  for (size_t i = 0; i < rows.size(); ++i) {
    const AblationRow& row = rows[i];
    const fs::path dir = out_dir / row.name;
    const fs::path record_path = dir / "row.json";
    AblationRowResult rr;
    rr.name = row.name;
    if (fs::exists(record_path)) {
      rr.record = ReadRowRecord(record_path);
      rr.skipped = true;
      LogInfo("ablation row ", row.name, ": already done (", record_path.string(), ")");
      // Evaluated again from its mesh under another protocol or GT, or without the per-class metrics
      // the labels now give.
      const bool lacks_classes = !labels.faces.empty() && !HasPerClass(rr.record);
      if (has_gt && (!EvaluatedWith(rr.record, protocol, gt) || lacks_classes) && fs::exists(dir / "mesh.ply")) {
        LogInfo("ablation row ", row.name, ": evaluated differently before (protocol, samples, GT mesh or labels); evaluating its mesh with ",
                protocol.name);
        const auto t0 = std::chrono::steady_clock::now();
        rr.record["metrics"] = evaluate(dir, ReadMeshPly(dir / "mesh.ply"), row.name);
        rr.record["protocol"] = protocol.name;
        rr.record["eval_seconds"] = Since(t0);
        rr.record["total_seconds"] = rr.record.value("train_seconds", 0.0) + rr.record.value("mesh_seconds", 0.0) +
                                     rr.record["eval_seconds"].get<double>();
        WriteJsonAtomic(record_path, rr.record);
      }
    } else {
      LogInfo("ablation row ", row.name, " (", row.description, "): training in ", dir.string());
      TrainRunOptions run;
      run.scene = scene;
      run.run_dir = dir;
      run.train = row_options[i];
      run.resume = fs::exists(dir / "checkpoints" / "latest");
      auto t0 = std::chrono::steady_clock::now();
      const TrainRunResult tr = RunTraining(run, stop, [&](const StepReport& s, double, double) {
        if (progress) progress(row.name, s);
      });
      if (tr.stopped_early) {
        result.interrupted = true;
        return result;
      }
      const double train_s = Since(t0);
      t0 = std::chrono::steady_clock::now();
      const MeshExtractionResult mr = ExtractMeshFromRun(dir, options.mesh);
      WriteMeshPly(dir / "mesh.tmp.ply", mr.mesh);
      fs::rename(dir / "mesh.tmp.ply", dir / "mesh.ply");
      const double mesh_s = Since(t0);
      nlohmann::json metrics;
      double eval_s = 0;
      if (has_gt) {
        t0 = std::chrono::steady_clock::now();
        metrics = evaluate(dir, mr.mesh, row.name);
        eval_s = Since(t0);
      }
      rr.record = {{"row", row.name},
                   {"description", row.description},
                   {"settings", row.settings},
                   {"model", run.train.model},
                   {"preset", options.preset},
                   {"iteration", tr.final_iteration},
                   {"resumed", run.resume},
                   {"train_seconds", train_s},
                   {"mesh_seconds", mesh_s},
                   {"eval_seconds", eval_s},
                   {"total_seconds", train_s + mesh_s + eval_s},
                   {"mesh_vertices", mr.mesh.vertices.size()},
                   {"mesh_triangles", mr.mesh.triangles.size()},
                   {"protocol", has_gt ? nlohmann::json(protocol.name) : nlohmann::json()},
                   {"metrics", metrics}};
      WriteJsonAtomic(record_path, rr.record);
    }
    result.rows.push_back(rr);
  }
  // The table holds every row finished in this folder, also those of earlier invocations (a later
  // `--rows 2dgs` adds its row to the table instead of replacing it), in the canonical order.
  for (const auto& d : DefaultAblationRows()) {
    const fs::path record_path = out_dir / d.name / "row.json";
    if (!fs::exists(record_path)) continue;
    const nlohmann::json record = ReadRowRecord(record_path);
    if (record.value("preset", std::string()) != options.preset) {
      LogWarning("ablation row ", d.name, " in ", out_dir.string(), " was trained with preset ",
                 record.value("preset", std::string("?")), ", not ", options.preset, ": left out of the table");
      continue;
    }
    if (has_gt && !EvaluatedWith(record, protocol, gt)) {
      LogWarning("ablation row ", d.name, " in ", out_dir.string(), " was evaluated with ",
                 record.value("protocol", nlohmann::json()).dump(), " (or another GT mesh), not as ", protocol.name,
                 " now: left out of the table (pass --rows ", d.name, " to evaluate it again)");
      continue;
    }
    records.push_back(record);
  }
  result.markdown = out_dir / "ablation.md";
  result.json = out_dir / "ablation.json";
  std::ostringstream md;
  md << "# Ablation on " << scene.string() << "\n\npreset " << options.preset;
  for (const auto& s : options.settings) md << ", --set " << s;
  md << "; protocol " << (has_gt ? protocol.name : std::string("none (no GT mesh)")) << "; CD = (Acc + Comp) / 2"
     << "; F-score at " << protocol.metrics.threshold * 100 << " cm; times are wall seconds of the invocation that ran the row.\n\n"
     << AblationMarkdown(records);
  WriteTextFileDurable(result.markdown, md.str());
  WriteJsonAtomic(result.json, {{"scene", fs::absolute(scene).string()},
                                {"preset", options.preset},
                                {"settings", options.settings},
                                {"protocol", has_gt ? nlohmann::json(protocol.name) : nlohmann::json()},
                                {"labels", labels.faces.empty() ? nlohmann::json() : nlohmann::json(labels.path.string())},
                                {"rows", records}});
  return result;
}

}  // namespace atlasgs
