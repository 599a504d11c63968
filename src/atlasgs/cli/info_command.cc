// `atlasgs info <scene>`: what a dataset holds, without decoding its images.
#include <iomanip>
#include <iostream>
#include <map>

#include "atlasgs/cli/command.h"
#include "atlasgs/scene/dataset_readers.h"

namespace atlasgs {
namespace {

struct InfoArgs {
  std::string scene;
  bool json = false;
};

nlohmann::json Describe(const Dataset& ds) {
  nlohmann::json j;
  j["path"] = ds.root.string();
  j["layout"] = LayoutName(ds.layout);
  j["frames"] = ds.frames.size();
  std::map<std::string, int> sizes;
  for (const auto& f : ds.frames)
    ++sizes[std::to_string(f.camera.intrinsics.width) + "x" + std::to_string(f.camera.intrinsics.height)];
  j["resolutions"] = sizes;
  if (!ds.frames.empty()) {
    const Intrinsics& k = ds.frames[0].camera.intrinsics;
    j["intrinsics_first_frame"] = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}};
    bool shared = true;
    for (const auto& f : ds.frames) {
      const Intrinsics& o = f.camera.intrinsics;
      shared &= o.fx == k.fx && o.fy == k.fy && o.cx == k.cx && o.cy == k.cy;
    }
    j["intrinsics_shared"] = shared;
  }
  j["priors"] = ds.metadata.value("prior_files", nlohmann::json::object());
  j["points"] = ds.points.size();
  j["points_have_tracks"] = ds.points.HasTracks();
  j["point_cloud_source"] = ds.metadata.value("point_cloud", "");
  const auto [lo, hi] = ds.PointBounds();
  j["points_bounds_min"] = {lo.x(), lo.y(), lo.z()};
  j["points_bounds_max"] = {hi.x(), hi.y(), hi.z()};
  const Eigen::Vector3d c = ds.CameraCentroid();
  j["camera_centroid"] = {c.x(), c.y(), c.z()};
  j["camera_extent"] = ds.CameraExtent();
  if (ds.structure) {
    const auto& s = *ds.structure;
    j["structure"] = {{"gravity_normal", {s.gravity_normal.x(), s.gravity_normal.y(), s.gravity_normal.z()}},
                      {"floor_offset", s.floor_offset},
                      {"ceiling_offset", s.has_ceiling ? nlohmann::json(s.ceiling_offset) : nlohmann::json()}};
  } else {
    j["structure"] = nullptr;
  }
  if (ds.metadata.contains("depth_prior")) j["depth_prior"] = ds.metadata["depth_prior"];
  return j;
}

void PrintHuman(const nlohmann::json& j) {
  auto vec = [](const nlohmann::json& v) {
    std::ostringstream s;
    s << std::fixed << std::setprecision(3) << "(" << v[0].get<double>() << ", " << v[1].get<double>() << ", "
      << v[2].get<double>() << ")";
    return s.str();
  };
  std::cout << "dataset      " << j["path"].get<std::string>() << "\n";
  std::cout << "layout       " << j["layout"].get<std::string>() << "\n";
  std::cout << "frames       " << j["frames"] << "\n";
  std::cout << "resolution  ";
  for (const auto& [size, n] : j["resolutions"].items()) std::cout << " " << size << " (" << n << " frames)";
  std::cout << "\n";
  if (j.contains("intrinsics_first_frame")) {
    const auto& k = j["intrinsics_first_frame"];
    std::cout << std::fixed << std::setprecision(3) << "intrinsics   fx " << k["fx"].get<double>() << "  fy "
              << k["fy"].get<double>() << "  cx " << k["cx"].get<double>() << "  cy " << k["cy"].get<double>()
              << (j["intrinsics_shared"].get<bool>() ? "  (shared by all frames)" : "  (first frame; others differ)")
              << "\n";
  }
  const int frames = j["frames"].get<int>();
  std::cout << "priors      ";
  for (const char* kind : {"depth", "normal", "semantics", "mask"}) {
    const int n = j["priors"].value(kind, 0);
    std::cout << " " << kind << " " << n << "/" << frames;
  }
  if (j.contains("depth_prior")) std::cout << "  (depth " << j["depth_prior"].get<std::string>() << ")";
  std::cout << "\n";
  std::cout << "points       " << j["points"] << (j["points_have_tracks"].get<bool>() ? " with tracks" : "")
            << "  [" << j["point_cloud_source"].get<std::string>() << "]\n";
  std::cout << "extent       points " << vec(j["points_bounds_min"]) << " .. " << vec(j["points_bounds_max"])
            << "; cameras centred at " << vec(j["camera_centroid"]) << ", radius "
            << std::setprecision(3) << j["camera_extent"].get<double>() << "\n";
  if (j["structure"].is_null()) {
    std::cout << "structure    none (sparse/structure_normal.txt absent)\n";
  } else {
    const auto& s = j["structure"];
    std::cout << "structure    n_g " << vec(s["gravity_normal"]) << "  d_f " << s["floor_offset"].get<double>()
              << "  d_c " << (s["ceiling_offset"].is_null() ? std::string("none") : std::to_string(s["ceiling_offset"].get<double>()))
              << "\n";
  }
}

CommandRunner Setup(CLI::App& app) {
  auto args = std::make_shared<InfoArgs>();
  auto* cmd = app.add_subcommand("info", "Describe a dataset: layout, frames, intrinsics, priors, points, structure");
  cmd->add_option("scene", args->scene, "Dataset folder (AtlasGS, COLMAP or MonoSDF layout)")->required();
  cmd->add_flag("--json", args->json, "Print machine-readable JSON");
  return [args] {
    DatasetOptions opt;
    opt.load_images = false;
    const Dataset ds = LoadDataset(args->scene, opt);
    const nlohmann::json j = Describe(ds);
    if (args->json) std::cout << j.dump(2) << "\n";
    else PrintHuman(j);
    return 0;
  };
}

const CommandRegistration kRegistration{"info", &Setup};

}  // namespace
}  // namespace atlasgs
