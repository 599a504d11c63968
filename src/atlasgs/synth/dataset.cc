#include "atlasgs/synth/dataset.h"

#include <nlohmann/json.hpp>
#include <omp.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iomanip>

#include "atlasgs/synth/colmap_sfm.h"
#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/image_noise.h"
#include "atlasgs/synth/low_texture.h"
#include "atlasgs/synth/mesh_io.h"
#include "atlasgs/synth/observable.h"
#include "atlasgs/synth/noise.h"
#include "atlasgs/synth/priors.h"
#include "atlasgs/synth/raycaster.h"
#include "atlasgs/synth/render.h"
#include "atlasgs/synth/trajectory.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

void WriteText(const fs::path& path, const std::string& text) {
  WriteFileBytesAtomic(path, std::vector<uint8_t>(text.begin(), text.end()));
}

nlohmann::json NoiseJson(const PriorNoiseModel& m) {
  return {{"depth_scale_range", m.depth_scale_range},   {"depth_shift_range_m", m.depth_shift_range},
          {"depth_distortion", m.depth_distortion},     {"depth_noise", m.depth_noise},
          {"normal_blur_sigma_px", m.normal_blur_sigma_px}, {"normal_noise_deg", m.normal_noise_deg},
          {"semantic_boundary_px", m.semantic_boundary_px}, {"semantic_blob_fraction", m.semantic_blob_fraction}};
}

// The rendering-realism settings, their parameters and what each frame's camera did; only written
// when they differ from the defaults, so that a default dataset stays byte-identical to earlier ones.
nlohmann::json RealismJson(const SynthOptions& o, const SynthScene& scene, const std::vector<std::string>& names,
                           const std::vector<ImageNoiseFrame>& frames) {
  nlohmann::json j = {{"realism", ToString(o.realism)},
                      {"image_noise", ToString(o.image_noise)},
                      {"texture", ToString(o.texture)},
                      {"lighting", ToString(o.lighting)},
                      {"sfm", ToString(o.sfm)},
                      {"trajectory", ToString(o.trajectory)}};
  if (o.image_noise == ImageNoiseLevel::kRealistic) {
    const ImageNoiseModel& m = o.image_noise_model;
    j["camera_model"] = {{"exposure_base", m.exposure_base},
                         {"exposure_sigma_stops", m.exposure_sigma_stops},
                         {"wb_sigma", m.wb_sigma},
                         {"vignetting_corner", m.vignetting_corner},
                         {"blur_sigma_px", m.blur_sigma_px},
                         {"noise_a", m.noise_a},
                         {"noise_b", m.noise_b},
                         {"tone_curve", "(x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14))^(1/2.2), clamped to 1"}};
    nlohmann::json per_frame = nlohmann::json::array();
    for (size_t v = 0; v < frames.size(); ++v)
      per_frame.push_back({{"name", names[v]},
                           {"exposure", frames[v].exposure},
                           {"wb_gains", {frames[v].wb_gains[0], frames[v].wb_gains[1], frames[v].wb_gains[2]}}});
    j["camera_frames"] = per_frame;
  }
  if (o.lighting == LightingMode::kSoft) {
    const SoftLightingModel& m = o.soft_lighting;
    j["soft_lighting"] = {{"light_radius_m", m.light_radius_m},         {"sun_half_angle_deg", m.sun_half_angle_deg},
                          {"shadow_rays", m.shadow_rays},               {"ao_rays", m.ao_rays},
                          {"ao_strength", m.ao_strength},               {"room_ao_distance_m", m.room_ao_distance_m},
                          {"street_ao_distance_m", m.street_ao_distance_m}};
  }
  if (o.texture == TextureDetail::kLow) {
    nlohmann::json posters = nlohmann::json::array();
    for (int f = 0; f < scene.NumFaces(); ++f) {
      if (scene.face_labels[f] != kLabelWall || (f > 0 && scene.face_materials[f - 1] == scene.face_materials[f]))
        continue;  // one entry per wall material
      for (const Poster& p : scene.materials[scene.face_materials[f]].posters)
        posters.push_back({{"wall", scene.face_parts[f]}, {"u", {p.u0, p.u1}}, {"v", {p.v0, p.v1}}});
    }
    j["paint_noise"] = {{"coarse", kLowPaintCoarse}, {"fine", kLowPaintFine}, {"fine_cells_per_m", kLowPaintFineFreq}};
    j["posters"] = posters;
  }
  return j;
}

}  // namespace

std::string SynthStem(int index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06d", index);
  return buf;
}

SynthOptions SmallSceneOptions(SynthSceneType scene) {
  SynthOptions o;
  o.scene = scene;
  o.num_views = 10;
  o.width = 80;
  o.height = 60;
  o.seed = 3;
  return o;
}

SynthSummary GenerateDataset(const SynthOptions& options, const fs::path& out_dir) {
  options.Validate();
  const auto t0 = Clock::now();
  for (const char* sub : {"images", "sparse", "depths", "normals", "semantics", "gt/depth", "gt/normal", "gt/semantic"})
    CreateFolders(out_dir / sub);

  SynthScene scene = BuildScene(options.scene, options.seed, options.tilt_gravity);
  if (options.texture == TextureDetail::kLow) ApplyLowTexture(&scene, options.seed);
  const RayCaster caster(scene.vertices, scene.triangles);
  const std::vector<Camera> cameras = SynthTrajectory(scene, options);
  const PriorNoiseModel noise = PriorNoiseModel::ForLevel(options.prior_noise);
  const int w = options.width, h = options.height, n = options.num_views;
  LogInfo("synth: ", ToString(options.scene), " scene, ", scene.NumFaces(), " triangles, ", n, " views at ", w, "x", h,
          ", seed ", options.seed, ", prior noise ", ToString(options.prior_noise));
  LogInfo("synth: realism ", ToString(options.realism), ": image noise ", ToString(options.image_noise), ", texture ",
          ToString(options.texture), ", lighting ", ToString(options.lighting), ", SfM ", ToString(options.sfm), ", trajectory ",
          ToString(options.trajectory));
  RenderSettings render_settings;
  render_settings.aa_grid = options.aa_grid;
  render_settings.lighting = options.lighting;
  render_settings.soft = options.soft_lighting;
  const bool camera_model = options.image_noise == ImageNoiseLevel::kRealistic;
  std::vector<ImageNoiseFrame> camera_frames(camera_model ? n : 0);
  for (size_t v = 0; v < camera_frames.size(); ++v)
    camera_frames[v] = DrawImageNoiseFrame(options.image_noise_model, options.seed, static_cast<int>(v));

  SynthSummary summary;
  summary.num_views = n;
  summary.num_faces = scene.NumFaces();
  std::vector<ImageU8> images(n);
  std::vector<std::vector<float>> responses(n);
  std::vector<std::string> names(n);
  std::vector<std::array<int64_t, 5>> view_label_counts(n);
  std::vector<double> render_s(n), prior_s(n), write_s(n);
  // Views in parallel (each view's inner loops then run on one thread): rendering, priors and the
  // file encoding all scale. Every random draw is keyed by (seed, view), so the result is the same
  // for any thread count. With few views the inner loops are parallel instead. Exceptions are
  // carried out of the parallel region.
  std::string first_error;
  const auto v0 = Clock::now();
#pragma omp parallel for schedule(dynamic, 1) if (n >= 2 * omp_get_max_threads())
  for (int v = 0; v < n; ++v) {
    try {
      const std::string stem = SynthStem(v);
      names[v] = stem + ".png";
      const auto r0 = Clock::now();
      ViewRender gt = RenderView(scene, caster, cameras[v], render_settings, synth_noise::Hash(options.seed, 100, v));
      // The simulated SfM detects keypoints on the image without sensor or Monte Carlo noise (with
      // soft lighting: the same rays lit simply): its matcher would link corner responses of noise
      // into tracks on plain walls that no real matcher makes. Texture and posters still count.
      responses[v] = CornerResponse(gt.simple_rgb.pixels.empty() ? gt.rgb : gt.simple_rgb);
      if (camera_model)
        gt.rgb = ApplyImageNoise(options.image_noise_model, camera_frames[v], w, h, std::move(gt.linear),
                                 synth_noise::Hash(options.seed, 310, v));
      const auto r1 = Clock::now();
      const PriorMaps prior =
          SimulatePriors(gt, cameras[v].intrinsics, noise, synth_noise::Hash(options.seed, 200, v));
      const auto r2 = Clock::now();
      std::array<int64_t, 5> counts{};
      for (uint8_t l : gt.label) ++counts[l == kLabelNone ? 4 : l];
      view_label_counts[v] = counts;

      WritePng(out_dir / "images" / names[v], gt.rgb);
      WriteNpy(out_dir / "depths" / (stem + ".npy"), NpyArray::FromFloat({h, w}, prior.depth.data()));
      WritePng(out_dir / "normals" / (stem + ".png"), EncodeNormalPng(prior.normal, w, h));
      WriteNpz(out_dir / "semantics" / (stem + ".npz"),
               {{"probabilities", NpyArray::FromFloat({h, w, 4}, prior.probabilities.data())},
                {"confidence", NpyArray::FromFloat({h, w}, prior.confidence.data())}});
      WriteNpy(out_dir / "gt" / "depth" / (stem + ".npy"), NpyArray::FromFloat({h, w}, gt.depth.data()));
      WriteNpy(out_dir / "gt" / "normal" / (stem + ".npy"), NpyArray::FromFloat({h, w, 3}, gt.normal.data()));
      ImageU8 sem{w, h, 1, gt.label};
      WritePng(out_dir / "gt" / "semantic" / names[v], sem);

      images[v] = std::move(gt.rgb);
      render_s[v] = Seconds(r0, r1);
      prior_s[v] = Seconds(r1, r2);
      write_s[v] = Seconds(r2, Clock::now());
    } catch (const std::exception& e) {
#pragma omp critical(synth_error)
      if (first_error.empty()) first_error = e.what();
    }
  }
  ATLASGS_CHECK(first_error.empty(), first_error);
  summary.views_seconds = Seconds(v0, Clock::now());
  std::array<int64_t, 5> label_counts{};
  for (int v = 0; v < n; ++v) {
    for (int i = 0; i < 5; ++i) label_counts[i] += view_label_counts[v][i];
    summary.render_seconds += render_s[v];
    summary.prior_seconds += prior_s[v];
    summary.write_seconds += write_s[v];
  }
  int64_t total = 0;
  for (int64_t c : label_counts) total += c;
  for (int i = 0; i < 5; ++i) summary.label_fractions[i] = static_cast<double>(label_counts[i]) / total;

  // SfM: simulated from the GT, or COLMAP on the rendered images.
  const auto s0 = Clock::now();
  const ColmapModel model =
      options.sfm == SfmSource::kColmap
          ? TriangulateSynthImages(scene, cameras, names, out_dir, options.colmap, &summary.sfm)
          : SimulateSfm(scene, caster, cameras, images, responses, names, options, &summary.sfm);
  summary.sfm_seconds = Seconds(s0, Clock::now());
  WriteColmapModelBinary(out_dir / "sparse", model);
  WriteColmapModelText(out_dir / "sparse", model);
  WritePointsPly(out_dir / "sparse" / "points3D.ply", model);

  // Ground truth.
  // Ground truth: the observable surface (synth/observable.h), not the rendered one with its faces
  // hidden under and behind solids.
  const SynthScene observable = ObservableSurface(scene);
  summary.num_gt_faces = observable.NumFaces();
  summary.rendered_area = SurfaceArea(scene);
  summary.gt_area = SurfaceArea(observable);
  WriteSynthMeshPly(out_dir / "gt" / "mesh.ply", observable);
  WriteNpy(out_dir / "gt" / "mesh_labels.npy", NpyArray::FromUint8({static_cast<int64_t>(observable.face_labels.size())},
                                                                   observable.face_labels.data()));
  {
    std::ostringstream s;
    s << std::setprecision(17) << scene.up_in_world.x() << ' ' << scene.up_in_world.y() << ' '
      << scene.up_in_world.z() << ' ' << scene.floor_offset << ' ' << scene.ceiling_offset << '\n';
    WriteText(out_dir / "gt" / "structure.txt", s.str());
  }
  nlohmann::json frames = nlohmann::json::array();
  for (int v = 0; v < n; ++v) {
    const Intrinsics& k = cameras[v].intrinsics;
    const Eigen::Matrix4d m = cameras[v].cam_from_world.Matrix();
    nlohmann::json rows = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
    frames.push_back({{"name", names[v]}, {"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy},
                      {"cx", k.cx}, {"cy", k.cy}, {"cam_from_world", rows}});
  }
  WriteText(out_dir / "gt" / "cameras.json", nlohmann::json({{"frames", frames}}).dump(1) + "\n");
  summary.total_seconds = Seconds(t0, Clock::now());
  const auto& st = summary.sfm;
  nlohmann::json info = {
      {"scene", ToString(options.scene)},
      {"seed", options.seed},
      {"num_views", n},
      {"width", w},
      {"height", h},
      {"horizontal_fov_deg", options.horizontal_fov_deg},
      {"aa_rays_per_pixel", options.aa_grid * options.aa_grid},
      {"has_ceiling", scene.has_ceiling},
      {"up", {scene.up_in_world.x(), scene.up_in_world.y(), scene.up_in_world.z()}},
      {"floor_offset", scene.floor_offset},
      {"ceiling_offset", scene.ceiling_offset},
      {"ceiling_height", scene.ceiling_height},
      {"prior_noise", ToString(options.prior_noise)},
      {"prior_noise_amplitudes", NoiseJson(noise)},
      {"num_triangles", scene.NumFaces()},
      {"gt_num_triangles", summary.num_gt_faces},
      {"gt_area", summary.gt_area},
      {"rendered_area", summary.rendered_area},
      {"num_walls", scene.num_walls},
      {"num_pieces", scene.num_pieces},
      {"label_fractions",
       {{"wall", summary.label_fractions[0]}, {"floor", summary.label_fractions[1]},
        {"ceiling", summary.label_fractions[2]}, {"other", summary.label_fractions[3]},
        {"nothing", summary.label_fractions[4]}}},
      {"sfm",
       {{"candidates", st.candidates}, {"points", st.points}, {"outliers", st.outliers},
        {"mean_track_length", st.mean_track_length}, {"position_noise_m", options.sfm_position_noise_m},
        {"keypoint_noise_px", options.sfm_keypoint_noise_px}, {"outlier_fraction", options.sfm_outlier_fraction},
        {"points_per_label",
         {{"wall", st.points_per_label[0]}, {"floor", st.points_per_label[1]},
          {"ceiling", st.points_per_label[2]}, {"other", st.points_per_label[3]}}}}}};
  if (options.sfm == SfmSource::kColmap) {
    // COLMAP's cloud, measured against the rendered surface; the simulation's parameters do not apply.
    nlohmann::json& j = info["sfm"];
    for (const char* key : {"candidates", "position_noise_m", "keypoint_noise_px", "outlier_fraction"}) j.erase(key);
    j["source"] = "colmap";
    j["matcher"] = ToString(options.colmap.matcher);
    j["images_with_points"] = st.images_with_points;
    j["outliers_definition"] = "points 5 cm or more from the rendered surface";
    j["median_distance_m"] = st.median_distance_m;
    j["p90_distance_m"] = st.p90_distance_m;
    j["max_distance_m"] = st.max_distance_m;
    j["points_farther_than_1m"] = st.far_points;
    j["points_per_label_within_5cm"] = {{"wall", st.points_per_label_within_5cm[0]},
                                        {"floor", st.points_per_label_within_5cm[1]},
                                        {"ceiling", st.points_per_label_within_5cm[2]},
                                        {"other", st.points_per_label_within_5cm[3]}};
  }
  if (!options.IsIdealRender() || options.realism != RealismLevel::kNone || options.sfm != SfmSource::kSimulated ||
      options.trajectory != TrajectoryKind::kLoop)
    info["rendering"] = RealismJson(options, scene, names, camera_frames);
  // (No timings in scene.json: apart from zip timestamps inside the .npz files, the dataset is
  // byte-for-byte deterministic for a seed.)
  WriteText(out_dir / "gt" / "scene.json", info.dump(1) + "\n");
  LogInfo("synth: wrote ", out_dir.string(), ": ", st.points, " SfM points (", st.outliers, " outliers, mean track ",
          st.mean_track_length, "); views ", summary.views_seconds, " s wall (render ", summary.render_seconds,
          " s, priors ", summary.prior_seconds, " s, write ", summary.write_seconds, " s summed), SfM ",
          summary.sfm_seconds, " s, total ", summary.total_seconds, " s");
  return summary;
}

}  // namespace atlasgs
