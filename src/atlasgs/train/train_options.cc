#include "atlasgs/train/train_options.h"

#include <cmath>
#include <limits>
#include <map>
#include <type_traits>

#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

// Every configurable field, by its dotted key. One list drives JSON output, overrides and --set.
template <typename Visitor>
void VisitFields(TrainOptions& o, Visitor&& v) {
  v("preset", o.preset);
  v("model", o.model);
  v("iterations", o.iterations);
  v("resolution", o.resolution);
  v("coarse_until", o.coarse_until);
  v("coarse_factor", o.coarse_factor);
  v("seed", o.seed);
  v("eval", o.eval);
  v("llffhold", o.llffhold);
  v("checkpoints", o.checkpoints);
  v("checkpoint_minutes", o.checkpoint_minutes);
  v("log_every", o.log_every);
  v("num_threads", o.num_threads);
  v("max_bad_steps", o.max_bad_steps);
  v("detach_semantics", o.detach_semantics);
  v("low_pass_depth", o.low_pass_depth);
  v("anchor.voxel_size", o.anchor.voxel_size);
  v("anchor.num_offsets", o.anchor.num_offsets);
  v("anchor.feature_dim", o.anchor.feature_dim);
  v("anchor.semantic_dim", o.anchor.semantic_dim);
  v("anchor.hidden_dim", o.anchor.hidden_dim);
  v("anchor.min_scale", o.anchor.min_scale);
  v("anchor.fused_decode", o.anchor.fused_decode);
  v("init_filter.enabled", o.init_filter.enabled);
  v("init_filter.neighbors", o.init_filter.neighbors);
  v("init_filter.std_ratio", o.init_filter.std_ratio);
  v("init.prior_points", o.init.prior_points);
  v("init.prior_stride_px", o.init.prior_stride_px);
  v("init.drop_depth_outliers", o.init.drop_depth_outliers);
  v("sky.enabled", o.sky.enabled);
  v("sky.detect", o.sky.detect);
  v("sky.lambda", o.sky.lambda);
  v("sky.min_elevation_deg", o.sky.min_elevation_deg);
  v("sky.min_fraction", o.sky.min_fraction);
  v("sky.lr.init", o.sky.lr.init);
  v("sky.lr.final", o.sky.lr.final);
  v("exposure.enabled", o.exposure.enabled);
  v("exposure.lr.init", o.exposure.lr.init);
  v("exposure.lr.final", o.exposure.lr.final);
  v("growth.grad_threshold", o.growth.grad_threshold);
  v("growth.update_depth", o.growth.update_depth);
  v("growth.hierarchy_factor", o.growth.hierarchy_factor);
  v("growth.init_factor", o.growth.init_factor);
  v("growth.success_threshold", o.growth.success_threshold);
  v("growth.min_opacity", o.growth.min_opacity);
  v("growth.max_base_log_scale", o.growth.max_base_log_scale);
  v("growth.skip_finer_levels_if_coarse_empty", o.growth.skip_finer_levels_if_coarse_empty);
  v("growth.max_anchors", o.growth.max_anchors);
  v("growth.pixels_per_anchor", o.growth.pixels_per_anchor);
  v("growth.stats_from", o.growth_schedule.stats_from);
  v("growth.densify_from", o.growth_schedule.densify_from);
  v("growth.densify_until", o.growth_schedule.densify_until);
  v("growth.interval", o.growth_schedule.interval);
  v("2dgs.max_sh_degree", o.surfels.max_sh_degree);
  v("2dgs.percent_dense", o.surfels.percent_dense);
  v("2dgs.grad_threshold", o.surfels.grad_threshold);
  v("2dgs.min_opacity", o.surfels.min_opacity);
  v("2dgs.max_screen_radius", o.surfels.max_screen_radius);
  v("2dgs.max_world_scale", o.surfels.max_world_scale);
  v("2dgs.densify_from", o.surfel_schedule.densify_from);
  v("2dgs.densify_until", o.surfel_schedule.densify_until);
  v("2dgs.interval", o.surfel_schedule.interval);
  v("2dgs.opacity_reset_interval", o.surfel_schedule.opacity_reset_interval);
  v("2dgs.sh_degree_interval", o.surfel_schedule.sh_degree_interval);
  auto lr = [&](const std::string& name, LrSchedule& s) {
    v("lr." + name + ".init", s.init);
    v("lr." + name + ".final", s.final);
    v("lr." + name + ".start", s.start);
  };
  lr("offset", o.lr.offset);
  lr("anchor_feat", o.lr.anchor_feat);
  lr("anchor_sem_feat", o.lr.anchor_sem_feat);
  lr("scaling", o.lr.scaling);
  lr("mlp_opacity", o.lr.mlp_opacity);
  lr("mlp_cov", o.lr.mlp_cov);
  lr("mlp_color", o.lr.mlp_color);
  lr("mlp_sem", o.lr.mlp_sem);
  lr("surfel_position", o.lr.surfel_position);
  lr("surfel_color", o.lr.surfel_color);
  lr("surfel_opacity", o.lr.surfel_opacity);
  lr("surfel_scaling", o.lr.surfel_scaling);
  lr("surfel_rotation", o.lr.surfel_rotation);
  lr("surfel_semantic", o.lr.surfel_semantic);
  LossOptions& l = o.loss;
  v("loss.lambda_dssim", l.lambda_dssim);
  v("loss.rgb", l.rgb);
  v("loss.depth", l.depth);
  v("loss.lambda_depth", l.lambda_depth);
  v("loss.depth_from", l.depth_from);
  v("loss.depth_grad_alpha", l.depth_grad_alpha);
  v("loss.depth_scales", l.depth_scales);
  v("loss.normal_prior", l.normal_prior);
  v("loss.lambda_normal_prior", l.lambda_normal_prior);
  v("loss.normal_prior_surface_weight", l.normal_prior_surface_weight);
  v("loss.normal_prior_ramp_until", l.normal_prior_ramp_until);
  v("loss.normal_consistency", l.normal_consistency);
  v("loss.lambda_normal_consistency", l.lambda_normal_consistency);
  v("loss.normal_consistency_from", l.normal_consistency_from);
  v("loss.normal_consistency_per_surfel", l.normal_consistency_per_surfel);
  v("loss.distortion", l.distortion);
  v("loss.lambda_distortion", l.lambda_distortion);
  v("loss.distortion_from", l.distortion_from);
  v("loss.semantic", l.semantic);
  v("loss.lambda_semantic", l.lambda_semantic);
  v("loss.semantic_from", l.semantic_from);
  v("loss.sfm_depth", l.sfm_depth);
  v("loss.lambda_sfm_depth", l.lambda_sfm_depth);
  v("loss.sfm_depth_from", l.sfm_depth_from);
  v("loss.sfm_depth_min_points", l.sfm_depth_min_points);
  v("loss.sfm_depth_propagate", l.sfm_depth_propagate);
  v("loss.sfm_depth_consensus", l.sfm_depth_consensus);
  v("loss.sfm_depth_smooth_map", l.sfm_depth_smooth_map);
  v("loss.sfm_depth_floor_plane", l.sfm_depth_floor_plane);
  StructureOptions& st = o.structure;
  v("structure.enabled", st.enabled);
  v("structure.l3d", st.l3d);
  v("structure.l2d", st.l2d);
  v("structure.lambda", st.lambda);
  v("structure.lambda_wall_2d", st.lambda_wall_2d);
  v("structure.lambda_horizontal_2d", st.lambda_horizontal_2d);
  v("structure.start", st.start);
  v("structure.l2d_from", st.l2d_from);
  v("structure.refit", st.refit);
  v("structure.update_full", st.update_full);
  v("structure.refit_only_missing", st.refit_only_missing);
  v("structure.prior_planes", st.prior_planes);
  v("structure.floor_photometric", st.floor_photometric);
  v("structure.learnable", st.learnable);
  v("structure.learn_measured_planes", st.learn_measured_planes);
  v("structure.planes_from_render", st.planes_from_render);
  v("structure.min_opacity_3d", st.min_opacity_3d);
  v("structure.min_opacity_refit", st.min_opacity_refit);
  v("structure.min_floor_surfels", st.min_floor_surfels);
  v("structure.min_ceiling_surfels", st.min_ceiling_surfels);
  v("structure.min_floor_inlier_fraction", st.min_floor_inlier_fraction);
  v("structure.detach_probability", st.detach_probability);
  v("structure.plane_scale", st.plane_scale);
  v("structure.weight_walls", st.weight_walls);
  v("structure.lr.init", st.lr.init);
  v("structure.lr.final", st.lr.final);
  v("structure.wall_directions", st.wall_directions);
  v("structure.lambda_wall_directions", st.lambda_wall_directions);
  v("structure.wall_directions_interval", st.wall_directions_interval);
  v("structure.max_wall_directions", st.max_wall_directions);
  v("structure.wall_directions_assign_deg", st.wall_directions_assign_deg);
  v("structure.wall_planes", st.wall_planes);
  v("structure.wall_planes_2d", st.wall_planes_2d);
  v("structure.lambda_wall_planes", st.lambda_wall_planes);
  v("structure.lambda_wall_planes_2d", st.lambda_wall_planes_2d);
  v("structure.wall_plane_max_distance", st.wall_plane_max_distance);
  v("structure.wall_plane_min_support", st.wall_plane_min_support);
  v("structure.wall_plane_depth_tolerance", st.wall_plane_depth_tolerance);
}

void SetPath(nlohmann::json& j, const std::string& dotted, const nlohmann::json& value) {
  nlohmann::json* node = &j;
  size_t start = 0;
  while (true) {
    const size_t dot = dotted.find('.', start);
    const std::string part = dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (dot == std::string::npos) {
      (*node)[part] = value;
      return;
    }
    node = &(*node)[part];
    start = dot + 1;
  }
}

// Flattens nested objects to dotted keys; arrays and scalars are leaves.
void Flatten(const nlohmann::json& j, const std::string& prefix, std::map<std::string, nlohmann::json>& out) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) Flatten(v, prefix.empty() ? k : prefix + "." + k, out);
  } else {
    out[prefix] = j;
  }
}

}  // namespace

double LrSchedule::At(double progress) const {
  if (progress < start || (init == 0 && final == 0)) return 0.0;
  const double t = start >= 1 ? 1.0 : std::clamp((progress - start) / (1 - start), 0.0, 1.0);
  return std::exp(std::log(init) * (1 - t) + std::log(final) * t);
}

double LossOptions::NormalPriorWeight(double progress) const {
  if (progress < normal_prior_ramp_until)
    return lambda_normal_prior * (normal_prior_ramp_until - progress) / normal_prior_ramp_until;
  return lambda_normal_prior;
}

void StructureOptions::Validate() const {
  ATLASGS_CHECK(lambda >= 0 && lambda_wall_2d >= 0 && lambda_horizontal_2d >= 0 && lambda_wall_directions >= 0,
                "structure: loss weights must be >= 0");
  ATLASGS_CHECK(start >= 0 && start <= 1, "structure.start is a fraction in [0, 1], got ", start);
  ATLASGS_CHECK(l2d_from >= 0 && l2d_from <= 1, "structure.l2d_from is a fraction in [0, 1], got ", l2d_from);
  ATLASGS_CHECK(min_opacity_3d >= 0 && min_opacity_3d < 1 && min_opacity_refit >= 0 && min_opacity_refit < 1,
                "structure: opacity thresholds must be in [0, 1)");
  ATLASGS_CHECK(min_floor_surfels >= 3 && min_ceiling_surfels >= 1, "structure: min_floor_surfels must be >= 3, "
                "min_ceiling_surfels >= 1");
  ATLASGS_CHECK(min_floor_inlier_fraction >= 0 && min_floor_inlier_fraction <= 1,
                "structure.min_floor_inlier_fraction must be in [0, 1], got ", min_floor_inlier_fraction);
  ATLASGS_CHECK(lr.init > 0 && lr.final > 0, "structure.lr.init and structure.lr.final must be > 0");
  ATLASGS_CHECK(plane_scale >= 0, "structure.plane_scale must be >= 0 (0 = the reference's |d|), got ", plane_scale);
  ATLASGS_CHECK(wall_directions_interval > 0 && wall_directions_interval <= 1,
                "structure.wall_directions_interval is a fraction in (0, 1]");
  ATLASGS_CHECK(max_wall_directions >= 1, "structure.max_wall_directions must be >= 1");
  ATLASGS_CHECK(wall_directions_assign_deg > 0 && wall_directions_assign_deg <= 90,
                "structure.wall_directions_assign_deg must be in (0, 90]");
  ATLASGS_CHECK(lambda_wall_planes >= 0 && lambda_wall_planes_2d >= 0, "structure: wall plane weights must be >= 0");
  ATLASGS_CHECK(wall_plane_max_distance > 0, "structure.wall_plane_max_distance must be > 0 (metres)");
  ATLASGS_CHECK(wall_plane_min_support >= 0 && wall_plane_min_support <= 1,
                "structure.wall_plane_min_support must be in [0, 1]");
}

void InitCloudOptions::Validate() const {
  ATLASGS_CHECK(prior_stride_px >= 1, "init.prior_stride_px must be >= 1, got ", prior_stride_px);
}

void SkyOptions::Validate() const {
  ATLASGS_CHECK(lambda >= 0, "sky.lambda must be >= 0, got ", lambda);
  ATLASGS_CHECK(min_elevation_deg >= 0 && min_elevation_deg < 90, "sky.min_elevation_deg must be in [0, 90), got ",
                min_elevation_deg);
  ATLASGS_CHECK(min_fraction >= 0 && min_fraction < 1, "sky.min_fraction must be in [0, 1), got ", min_fraction);
  ATLASGS_CHECK(lr.init > 0 && lr.final > 0, "sky.lr.init and sky.lr.final must be > 0");
}

void ExposureOptions::Validate() const {
  ATLASGS_CHECK(lr.init > 0 && lr.final > 0, "exposure.lr.init and exposure.lr.final must be > 0");
}

int TrainOptions::At(double fraction) const {
  return std::max(0, static_cast<int>(std::lround(fraction * iterations)));
}

void TrainOptions::Validate() const {
  ATLASGS_CHECK(model == "atlasgs" || model == "2dgs", "model must be 'atlasgs' or '2dgs', got '", model, "'");
  ATLASGS_CHECK(iterations > 0, "iterations must be > 0, got ", iterations);
  raster_kernels::ParseLowPassDepth(low_pass_depth);
  ATLASGS_CHECK(resolution >= 1, "resolution must be >= 1, got ", resolution);
  ATLASGS_CHECK(coarse_until >= 0 && coarse_until < 1, "coarse_until must be a fraction in [0, 1), got ", coarse_until);
  ATLASGS_CHECK(coarse_factor >= 1 && std::isfinite(coarse_factor), "coarse_factor must be >= 1, got ", coarse_factor);
  ATLASGS_CHECK(llffhold >= 2, "llffhold must be >= 2");
  ATLASGS_CHECK(log_every > 0, "log_every must be > 0");
  ATLASGS_CHECK(At(growth_schedule.interval) >= 1, "growth.interval x iterations must be >= 1 iteration");
  for (double c : checkpoints) ATLASGS_CHECK(c > 0 && c <= 1, "checkpoints are fractions in (0, 1], got ", c);
  ATLASGS_CHECK(max_bad_steps >= 1, "max_bad_steps must be >= 1, got ", max_bad_steps);
  ATLASGS_CHECK(checkpoint_minutes >= 0, "checkpoint_minutes must be >= 0, got ", checkpoint_minutes);
  ATLASGS_CHECK(loss.lambda_sfm_depth >= 0 && loss.sfm_depth_from >= 0 && loss.sfm_depth_from <= 1,
                "loss.lambda_sfm_depth must be >= 0 and loss.sfm_depth_from a fraction in [0, 1]");
  ATLASGS_CHECK(loss.sfm_depth_min_points >= 3, "loss.sfm_depth_min_points must be >= 3");
  ATLASGS_CHECK(loss.sfm_depth_consensus >= 0 && loss.sfm_depth_consensus <= 20,
                "loss.sfm_depth_consensus must be a number of rounds in [0, 20], got ", loss.sfm_depth_consensus);
  ATLASGS_CHECK(!loss.sfm_depth_smooth_map || loss.sfm_depth_consensus > 0,
                "loss.sfm_depth_smooth_map needs loss.sfm_depth_consensus > 0 (the map is fitted in its rounds)");
  init_filter.Validate();
  init.Validate();
  exposure.Validate();
  anchor.Validate();
  growth.Validate();
  sky.Validate();
  surfels.Validate();
  structure.Validate();
  if (model == "2dgs") ATLASGS_CHECK(At(surfel_schedule.interval) >= 1, "2dgs.interval x iterations must be >= 1");
}

namespace {
// Whether a JSON value is an integer that integer type T holds (a float only when integral and
// exactly representable).
template <typename T>
bool FitsInteger(const nlohmann::json& value) {
  using L = std::numeric_limits<T>;
  if (value.is_number_unsigned()) return value.get<uint64_t>() <= static_cast<uint64_t>(L::max());
  if (value.is_number_integer()) {
    const int64_t i = value.get<int64_t>();
    return i < 0 ? (L::is_signed && i >= static_cast<int64_t>(L::min()))
                 : static_cast<uint64_t>(i) <= static_cast<uint64_t>(L::max());
  }
  if (value.is_number_float()) {
    const double d = value.get<double>();
    return std::floor(d) == d && std::abs(d) < 9007199254740992.0 && d >= static_cast<double>(L::min()) &&
           d <= static_cast<double>(L::max());
  }
  return false;
}
}  // namespace

nlohmann::json ToJson(const TrainOptions& options) {
  nlohmann::json j = nlohmann::json::object();
  TrainOptions copy = options;
  VisitFields(copy, [&](const std::string& key, auto& field) { SetPath(j, key, field); });
  return j;
}

void ApplyJson(TrainOptions& options, const nlohmann::json& overrides, const std::string& source) {
  ATLASGS_CHECK(overrides.is_object(), source, ": configuration must be a JSON object");
  std::map<std::string, nlohmann::json> flat;
  Flatten(overrides, "", flat);
  for (const auto& entry : flat) {  // not a structured binding: the lambda below captures them
    const std::string& key = entry.first;
    const nlohmann::json& value = entry.second;
    if (key == "low_pass_centre_depth") {  // the boolean of earlier versions' configurations
      ATLASGS_CHECK(value.is_boolean(), source, ": '", key, "' has the wrong type (got ", value.dump(), ")");
      options.low_pass_depth = value.get<bool>() ? "centre" : "intersection";
      continue;
    }
    bool found = false;
    VisitFields(options, [&](const std::string& k, auto& field) {
      if (k != key) return;
      found = true;
      using T = std::decay_t<decltype(field)>;
      if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
        // nlohmann converts any number to an integer field, out-of-range floats with undefined
        // behaviour (fuzz finding: "iterations": 3e19): only integers in the field's range pass.
        ATLASGS_CHECK(FitsInteger<T>(value), source, ": '", key, "' must be an integer in [",
                      std::numeric_limits<T>::min(), ", ", std::numeric_limits<T>::max(), "] (got ", value.dump(), ")");
      }
      try {
        field = value.get<T>();
      } catch (const nlohmann::json::exception&) {
        throw Error(StrCat(source, ": '", key, "' has the wrong type (got ", value.dump(), ")"));
      }
    });
    ATLASGS_CHECK(found, source, ": unknown option '", key, "'");
  }
}

void ApplySetting(TrainOptions& options, const std::string& assignment) {
  const size_t eq = assignment.find('=');
  ATLASGS_CHECK(eq != std::string::npos && eq > 0, "--set expects key=value, got '", assignment, "'");
  const std::string key = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  nlohmann::json value = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) value = text;
  nlohmann::json j = nlohmann::json::object();
  SetPath(j, key, value);
  ApplyJson(options, j, "--set " + assignment);
}

}  // namespace atlasgs
