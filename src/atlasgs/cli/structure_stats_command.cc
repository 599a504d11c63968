// `atlasgs structure-stats <run>`: how well a trained run obeys the Atlanta structure (wall
// verticality, floor/ceiling flatness and plane distance, against the learned and the GT structure)
// and its expected-depth error against GT depth, with the rendered / GT depth ratio per GT class; JSON
// on stdout or to -o, the per-class ratios also as a table (on stderr when stdout carries the JSON).
#include <cmath>
#include <cstdio>
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/eval/labels.h"
#include "atlasgs/train/structure_diagnostics.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace {

// A per-class percentile table of the JSON (`title` names the values).
void PrintClassTable(std::ostream& out, const nlohmann::json& d, const std::string& key, const std::string& title,
                     const std::string& views_key) {
  if (!d.contains(key)) return;
  out << title << " per GT class (" << d[views_key] << " " << d["split"].get<std::string>()
      << " views):\n  class      pixels     p10  median     p90\n";
  char buf[128];
  for (const char* name : kSemanticClassNames) {
    const nlohmann::json& c = d[key][name];
    if (c["median"].is_null())
      std::snprintf(buf, sizeof buf, "  %-7s  %9lld     n/a\n", name, c["pixels"].get<long long>());
    else
      std::snprintf(buf, sizeof buf, "  %-7s  %9lld  %6.3f  %6.3f  %6.3f\n", name, c["pixels"].get<long long>(),
                    c["p10"].get<double>(), c["median"].get<double>(), c["p90"].get<double>());
    out << buf;
  }
}

void PrintDepthRatios(std::ostream& out, const nlohmann::json& j) {
  if (!j.contains("depth")) return;
  PrintClassTable(out, j["depth"], "ratio_by_class", "rendered / GT depth", "ratio_by_class_views");
  PrintClassTable(out, j["depth"], "target_ratio_by_class", "anchored depth target (loss.sfm_depth) / GT depth",
                  "target_ratio_by_class_views");
  PrintClassTable(out, j["depth"], "rendered_normal_by_class",
                  "rendered normal against GT gravity (walls |n.g|, floor and ceiling 1-|n.g|, alpha > 0.5)",
                  "ratio_by_class_views");
}

// The decoded surfels' medians, all of them and weighted by what each shows (the surface the views see).
void PrintSurfelStats(std::ostream& out, const nlohmann::json& j) {
  const bool gt = j.contains("stats_vs_gt");
  const nlohmann::json& s = gt ? j["stats_vs_gt"] : j["stats_vs_learned"];
  out << "decoded surfels of " << j["surfel_stats_views"] << " training views against the "
      << (gt ? "GT" : "learned") << " structure: all above the opacity threshold / weighted by their blend weights\n"
      << "  class    statistic          surfels   median  |  surfels   median\n";
  // class, statistic, count key, median key
  const char* const rows[][4] = {{"wall", "|n.g|", "walls", "wall_median_abs_cos"},
                                 {"floor", "1-|n.g|", "floors", "floor_median_one_minus_abs_cos"},
                                 {"floor", "plane distance", "floors", "floor_median_distance"},
                                 {"ceiling", "1-|n.g|", "ceilings", "ceiling_median_one_minus_abs_cos"},
                                 {"ceiling", "plane distance", "ceilings", "ceiling_median_distance"}};
  auto value = [](const nlohmann::json& v) { return v.is_null() ? std::nan("") : v.get<double>(); };
  const nlohmann::json& seen = s["by_contribution"];
  char buf[160];
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "  %-7s  %-15s  %9lld  %7.4f  | %8lld  %7.4f\n", r[0], r[1],
                  s[r[2]].get<long long>(), value(s[r[3]]), seen[r[2]].get<long long>(), value(seen[r[3]]));
    out << buf;
  }
}

struct StatsArgs {
  std::string run, output, split = "train";
  bool no_depth = false;
  double min_opacity = 0.05;
};

CommandRunner Setup(CLI::App& app) {
  auto a = std::make_shared<StatsArgs>();
  auto* cmd = app.add_subcommand("structure-stats", "Atlanta-structure statistics and depth error of a trained run");
  cmd->add_option("run", a->run, "Run folder")->required();
  cmd->add_option("--split", a->split, "Views for the depth error: train | test")->capture_default_str();
  cmd->add_flag("--no-depth", a->no_depth, "Skip the depth error (only the surfel statistics' views are rendered)");
  cmd->add_option("--min-opacity", a->min_opacity, "Surfels counted in the statistics")->capture_default_str();
  cmd->add_option("-o,--output", a->output, "Write the JSON here instead of stdout");
  return [a] {
    StructureDiagnosticsOptions o;
    o.split = a->split;
    o.depth = !a->no_depth;
    o.min_opacity = a->min_opacity;
    const nlohmann::json j = StructureDiagnostics(a->run, o);
    if (a->output.empty()) {
      std::cout << j.dump(2) << "\n";
      PrintSurfelStats(std::cerr, j);
      PrintDepthRatios(std::cerr, j);
    } else {
      PrintSurfelStats(std::cout, j);
      PrintDepthRatios(std::cout, j);
      WriteTextFileDurable(a->output, j.dump(2) + "\n");
      std::cout << "wrote " << a->output << "\n";
    }
    return 0;
  };
}

const CommandRegistration kRegistration{"structure-stats", &Setup};

}  // namespace
}  // namespace atlasgs
