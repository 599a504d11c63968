#include "atlasgs/train/structure_prior.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "atlasgs/atlanta/structure_estimation.h"
#include "atlasgs/atlanta/structure_losses.h"
#include "atlasgs/atlanta/structure_refit.h"
#include "atlasgs/atlanta/wall_planes.h"
#include "atlasgs/train/losses.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/serialize.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace {

constexpr const char* kParam = "structure";

std::string Describe(const AtlantaStructure& s) {
  std::ostringstream o;
  o << std::setprecision(5) << "n_g = (" << s.gravity_normal.x() << ", " << s.gravity_normal.y() << ", "
    << s.gravity_normal.z() << "), d_f = " << s.floor_offset;
  if (s.has_ceiling) o << ", d_c = " << s.ceiling_offset;
  else o << ", no ceiling (outdoor mode)";
  return o.str();
}

}  // namespace

StructurePrior::StructurePrior(const TrainOptions& options, const Dataset& dataset)
    : options_(options), dataset_(dataset) {
  params_.Add(kParam, torch::tensor({0.f, 0.f, 1.f, 0.f, 0.f}), 0);
}

void StructurePrior::Initialize(const LabelledPoints* supplement) {
  const StructureOptions& o = options_.structure;
  AtlantaStructure s;
  source_ = "default [0, 0, 1, 0, 0]";
  floor_measured_ = ceiling_measured_ = false;
  if (dataset_.structure) {
    s = *dataset_.structure;
    source_ = "dataset (sparse/structure_normal.txt)";
    floor_measured_ = true;
    ceiling_measured_ = s.has_ceiling;
  } else if (o.enabled && dataset_.points.size() > 0) {
    try {
      const StructureEstimate est = EstimateStructure(dataset_, LiftSemantics(dataset_), {}, supplement);
      for (const auto& w : est.warnings) LogWarning("structure estimation: ", w);
      s = est.structure;
      floor_measured_ = est.floor_measured;
      ceiling_measured_ = s.has_ceiling;
      source_ = StrCat("estimated (gravity from ", est.gravity_source,
                       s.has_ceiling ? StrCat("; ceiling from ", est.ceiling_source) : std::string(), ")");
    } catch (const Error& e) {
      LogWarning("structure estimation failed (", e.what(), "): using the default [0, 0, 1, 0, 0]");
    }
  }
  Set(s);
  wall_directions_.clear();
  wall_planes_.clear();
  if (o.enabled) LogInfo("structure: ", source_, ": ", atlasgs::Describe(Current()));
}

void StructurePrior::Set(const AtlantaStructure& s) {
  torch::NoGradGuard g;
  const Eigen::Vector3d n = s.gravity_normal.normalized();
  params_.Param(kParam).copy_(torch::tensor({static_cast<float>(n.x()), static_cast<float>(n.y()),
                                             static_cast<float>(n.z()), static_cast<float>(s.floor_offset),
                                             static_cast<float>(s.has_ceiling ? s.ceiling_offset : 0.0)}));
  has_ceiling_ = s.has_ceiling;
  params_.ResetState(kParam);
}

std::array<double, 5> StructurePrior::Raw() const {
  const torch::Tensor p = params_.Param(kParam).detach().to(torch::kFloat64).contiguous();
  std::array<double, 5> r;
  for (int i = 0; i < 5; ++i) r[i] = p.data_ptr<double>()[i];
  return r;
}

AtlantaStructure StructurePrior::Current() const {
  const std::array<double, 5> r = Raw();
  AtlantaStructure s;
  s.gravity_normal = Eigen::Vector3d(r[0], r[1], r[2]).normalized();
  s.floor_offset = r[3];
  s.has_ceiling = has_ceiling_;
  s.ceiling_offset = has_ceiling_ ? r[4] : 0.0;
  return s;
}

bool StructurePrior::Enabled() const { return options_.structure.enabled && dataset_.NumWithSemantics() > 0; }
int StructurePrior::RefitIteration() const { return std::max(1, options_.At(options_.structure.start)); }
bool StructurePrior::L3dActive(int it) const {
  return Enabled() && options_.structure.l3d && it > options_.At(options_.structure.start);
}
bool StructurePrior::L2dActive(int it) const {
  const StructureOptions& o = options_.structure;
  return Enabled() && o.l2d && it > options_.At(o.l2d_from) && it > options_.At(o.start);
}
bool StructurePrior::WallDirectionsActive(int it) const {
  return Enabled() && options_.structure.wall_directions && it > options_.At(options_.structure.start) &&
         !wall_directions_.empty();
}
bool StructurePrior::WallPlanesActive(int it) const {
  const StructureOptions& o = options_.structure;
  return Enabled() && (o.wall_planes || o.wall_planes_2d) && it > options_.At(o.start) && !wall_planes_.empty();
}
bool StructurePrior::ClusteringWalls() const {
  const StructureOptions& o = options_.structure;
  return o.wall_directions || o.wall_planes || o.wall_planes_2d;
}

void StructurePrior::Prepare(int it) {
  const double progress = static_cast<double>(it) / options_.iterations;
  const StructureOptions& o = options_.structure;
  params_.SetLr(kParam, Enabled() && o.learnable && !o.planes_from_render ? o.Lr().At(progress) : 0.0);
}

std::array<bool, 5> StructurePrior::Learned() const {
  const StructureOptions& o = options_.structure;
  const bool any = Enabled() && o.learnable && !o.planes_from_render;
  const bool floor = any && (o.learn_measured_planes || !floor_measured_);
  const bool ceiling = any && has_ceiling_ && (o.learn_measured_planes || !ceiling_measured_);
  return {floor, floor, floor, floor, ceiling};
}

void StructurePrior::Step() {
  torch::Tensor grad = params_.Param(kParam).grad();
  if (grad.defined()) {
    torch::NoGradGuard g;
    const std::array<bool, 5> learned = Learned();
    for (int i = 0; i < 5; ++i)
      if (!learned[i]) grad[i].zero_();
  }
  params_.Step();
}

void StructurePrior::ClusterWalls(const DecodedSurfels& all, const RenderedSurface& surface) {
  const StructureOptions& o = options_.structure;
  torch::NoGradGuard g;
  WallDirectionOptions w;
  w.max_directions = o.max_wall_directions;
  w.assign_deg = o.wall_directions_assign_deg;
  wall_planes_.clear();
  if (!(o.wall_planes || o.wall_planes_2d)) {
    const torch::Tensor walls =
        ((all.opacities.reshape({-1}) > o.min_opacity_refit) & (all.semantics.argmax(1) == kWall)).nonzero().squeeze(1);
    wall_directions_ = ClusterWallDirections(SurfelNormals(all.quats.index_select(0, walls)),
                                             all.opacities.reshape({-1}).index_select(0, walls),
                                             Current().gravity_normal, w);
    return;
  }
  // Planes (and then the directions too) from the rendered wall surface of the training views, not
  // from the decoded surfels: the anchors decode many surfels behind and around the surface a view
  // sees (realistic room: median |n . n_g| 0.33 over the wall surfels), and their offsets scatter
  // beyond any wall's width (every plane's tolerance at its 15 cm cap, 2-3 % support each), while the
  // rendered depth is what the mesh fuses.
  const RenderedSurface walls = surface.Select(kWall);
  wall_directions_ = ClusterWallDirections(walls.normals, walls.areas, Current().gravity_normal, w);
  WallPlaneOptions p;
  p.assign_deg = o.wall_directions_assign_deg;
  p.max_distance_m = o.wall_plane_max_distance;
  p.min_support = o.wall_plane_min_support;
  p.seed = options_.seed;
  wall_planes_ = ClusterWallPlanes(walls.points, walls.normals, walls.areas, Current().gravity_normal, p);
}

std::string StructurePrior::FollowRenderedPlanes(const RenderedSurface& surface) {
  const StructureOptions& o = options_.structure;
  torch::NoGradGuard g;
  const Eigen::Vector3d n = Current().gravity_normal;
  std::ostringstream s;
  s << std::setprecision(5);
  auto follow = [&](int label, int index, const char* name) {
    const RenderedSurface rows = surface.Select(label);
    const std::optional<double> offset = HorizontalPlaneOffset(rows.points, rows.normals, rows.areas, n,
                                                               o.wall_directions_assign_deg, kMinHorizontalPlaneRows);
    torch::Tensor& p = params_.Param(kParam);
    if (!offset) {
      s << "; " << name << " kept at " << p[index].item<double>() << " (fewer than " << kMinHorizontalPlaneRows
        << " rendered " << name << " pixels)";
      return;
    }
    s << "; " << name << " " << p[index].item<double>() << " -> " << *offset << " (rendered surface)";
    p[index] = static_cast<float>(*offset);
  };
  follow(kFloor, 3, "floor");
  if (has_ceiling_) follow(kCeiling, 4, "ceiling");
  params_.ResetState(kParam);
  return s.str();
}

StructurePrior::RenderedSurface StructurePrior::RenderedSurface::Select(int label) const {
  const torch::Tensor idx = (labels == label).nonzero().squeeze(1);
  RenderedSurface s{points.index_select(0, idx), normals.index_select(0, idx), sides.index_select(0, idx),
                    labels.index_select(0, idx), {}};
  // A pixel covers z^2 / (fx fy) of a fronto-parallel surface: close views do not outvote far ones.
  // z is capped at twice the class's median: a floater far behind the room must not outweigh its walls.
  const torch::Tensor capped = s.sides.numel() > 0 ? s.sides.clamp_max(2 * s.sides.median().item<double>()) : s.sides;
  s.areas = capped * capped;
  return s;
}

StructurePrior::RenderedSurface StructurePrior::RenderSurface(const WallViews& views) const {
  std::vector<torch::Tensor> pts, nrm, area, lab;  // area: the side z / sqrt(fx fy) of a pixel
  const int n = static_cast<int>(views.views.size());
  const int count = std::min(n, kWallClusterViews);
  for (int i = 0; i < count; ++i) {
    const Camera& camera = dataset_.frames[views.views[static_cast<size_t>(i) * n / count]].camera;
    const ViewMaps maps = RenderView(views.model->DecodeForView(camera), camera, views.settings);
    auto stride = [](const torch::Tensor& m) {
      return m.slice(0, 0, {}, kWallClusterStride).slice(1, 0, {}, kWallClusterStride);
    };
    const torch::Tensor keep = stride((maps.alpha > 0.5) & (maps.depth > 0)).reshape({-1}).nonzero().squeeze(1);
    auto sub = [&](const torch::Tensor& m) { return stride(m).reshape({-1, 3}).index_select(0, keep); };
    const Eigen::Vector3d& t = camera.cam_from_world.translation;
    const torch::Tensor rot = MatrixTensor(camera.cam_from_world.rotation, torch::kFloat64);
    const torch::Tensor tr = torch::tensor({t.x(), t.y(), t.z()}, torch::kFloat64);
    // x_world = R^T (x_cam - t), rows: (x_cam - t) R; normals n_world = R^T n_cam.
    pts.push_back(torch::matmul(sub(DepthToCameraPoints(maps.depth, camera.intrinsics)).to(torch::kFloat64) - tr, rot));
    nrm.push_back(torch::matmul(sub(maps.normal).to(torch::kFloat64), rot));
    lab.push_back(stride(maps.semantics.argmax(2)).reshape({-1}).index_select(0, keep));
    const torch::Tensor z = stride(maps.depth).reshape({-1}).index_select(0, keep).to(torch::kFloat64);
    area.push_back(z / std::sqrt(camera.intrinsics.fx * camera.intrinsics.fy));
  }
  RenderedSurface s;
  s.sides = area.empty() ? torch::zeros({0}, torch::kFloat64) : torch::cat(area);
  s.points = pts.empty() ? torch::zeros({0, 3}, torch::kFloat64) : torch::cat(pts);
  s.normals = nrm.empty() ? torch::zeros({0, 3}, torch::kFloat64) : torch::cat(nrm);
  s.labels = lab.empty() ? torch::zeros({0}, torch::kLong) : torch::cat(lab);
  return s;
}

std::string StructurePrior::Update(int it, const ModelDriver& model, const WallViews& views) {
  const StructureOptions& o = options_.structure;
  if (!Enabled()) return "";
  const int refit_it = RefitIteration();
  const bool keep_floor = o.refit_only_missing && floor_measured_;
  const bool keep_ceiling = o.refit_only_missing && ceiling_measured_;
  const bool refit = o.refit && it == refit_it && !(keep_floor && keep_ceiling);
  std::string line;
  if (o.refit && it == refit_it && !refit)
    line = StrCat("structure re-fit at iteration ", it, " skipped: floor and ceiling were measured at the start ",
                  "(structure.refit_only_missing): ", atlasgs::Describe(Current()));
  const int every = std::max(1, options_.At(o.wall_directions_interval));
  const bool due = it >= refit_it && (it - refit_it) % every == 0;
  const bool cluster = ClusteringWalls() && due;
  const bool follow = o.planes_from_render && due;
  if (!refit && !cluster && !follow) return line;
  torch::NoGradGuard g;
  // Every surfel of the model, for the re-fit and the surfel-based wall directions only: the wall
  // planes and the planes that follow the rendered surface render views instead, and decoding the
  // whole model is not free.
  const bool planes = o.wall_planes || o.wall_planes_2d;
  const DecodedSurfels all = refit || (cluster && !planes) ? model.DecodeAll() : DecodedSurfels{};
  const RenderedSurface surface = (cluster && planes) || follow ? RenderSurface(views) : RenderedSurface{};
  if (refit) {
    StructureRefitOptions r;
    r.min_opacity = o.min_opacity_refit;
    r.min_floor_surfels = o.min_floor_surfels;
    r.min_ceiling_surfels = o.min_ceiling_surfels;
    r.min_floor_inlier_fraction = o.min_floor_inlier_fraction;
    r.update_full = o.update_full;
    r.keep_floor = keep_floor;
    r.ransac.seed = options_.seed;
    const StructureRefit fit =
        all.size() > 0 ? RefitStructure(all.means, all.opacities, all.semantics, Current(), dataset_.CameraCentroid(), r)
                       : StructureRefit{Current()};
    for (const auto& w : fit.warnings) LogWarning("iteration ", it, ": ", w);
    if (all.size() == 0) LogWarning("iteration ", it, ": structure re-fit: the model has no surfel");
    if (fit.refitted) {
      torch::NoGradGuard ng;
      torch::Tensor& p = params_.Param(kParam);
      if (o.update_full && !keep_floor) {
        AtlantaStructure next = fit.structure;
        if (keep_ceiling) next.ceiling_offset = Current().ceiling_offset, next.has_ceiling = has_ceiling_;
        Set(next);
      } else {
        // Keep the raw normal (its scale too); only the offsets change, and only those not measured at
        // the start when structure.refit_only_missing is on.
        if (!keep_floor) p[3] = static_cast<float>(fit.structure.floor_offset);
        if (!keep_ceiling) {
          p[4] = static_cast<float>(fit.structure.has_ceiling ? fit.structure.ceiling_offset : 0.0);
          has_ceiling_ = fit.structure.has_ceiling;
        }
        params_.ResetState(kParam);
      }
      const double change = std::acos(std::clamp(std::abs(fit.fitted_normal.dot(Current().gravity_normal)), 0.0, 1.0));
      line = StrCat("structure re-fit at iteration ", it, " from ", fit.floor_surfels, " floor surfels (",
                    fit.floor_inliers, " inliers", fit.floor_kept ? ", too few: floor kept" : "", "), ", fit.ceiling_surfels, " ceiling surfels: ",
                    atlasgs::Describe(Current()), "; fitted normal ", change * 180 / M_PI, " deg from it",
                    o.update_full && !keep_floor ? "" : " (normal kept)",
                    keep_floor ? "; floor kept (measured at the start)" : "",
                    keep_ceiling ? "; ceiling kept (measured at the start)" : "");
    } else {
      line = StrCat("structure re-fit at iteration ", it, " skipped: ", atlasgs::Describe(Current()));
    }
  }
  if (follow) {
    const std::string f = FollowRenderedPlanes(surface);  // "; floor a -> b ..."
    line += line.empty() ? StrCat("structure at iteration ", it, ": ", f.substr(2)) : f;
  }
  if (cluster) {
    ClusterWalls(all, surface);
    std::ostringstream s;
    s << std::setprecision(4) << (line.empty() ? "" : "; ") << wall_directions_.size() << " wall directions";
    for (const auto& d : wall_directions_) s << " (" << d.x() << ", " << d.y() << ", " << d.z() << ")";
    if (planes) {
      s << "; " << wall_planes_.size() << " wall planes (offset/tolerance/support)";
      for (const auto& p : wall_planes_) s << " " << p.offset << "/" << p.tolerance << "/" << p.support;
    }
    line += s.str();
  }
  return line;
}

std::map<std::string, torch::Tensor> StructurePrior::Losses(int it, const DecodedSurfels& s, const ViewMaps& maps,
                                                            const Camera& camera) const {
  const StructureOptions& o = options_.structure;
  std::map<std::string, torch::Tensor> out;
  const torch::Tensor& st = params_.Param(kParam);
  const bool l3d = L3dActive(it), walls = WallDirectionsActive(it), planes = WallPlanesActive(it);
  if ((l3d || walls || (planes && o.wall_planes)) && s.size() > 0) {
    torch::Tensor select;
    {
      torch::NoGradGuard g;
      select = (maps.raw.radii > 0) & (s.opacities.detach().reshape({-1}) > o.min_opacity_3d);
    }
    // The reference lets L3D's probability weights train the semantic MLP, so a surfel can lower the
    // loss by changing its label instead of its position (synth room: floor/ceiling-labelled surfels
    // fall 20-30x). detach_probability stops that; measured worse (see train_options.h).
    const torch::Tensor sem = o.detach_probability ? s.semantics.detach() : s.semantics;
    Structure3dOptions l3d_options;
    l3d_options.plane_scale = o.plane_scale;
    l3d_options.weight_walls = o.weight_walls;
    if (l3d)
      out["l3d"] = o.lambda * Structure3dLoss(s.means, s.quats, sem, select, st, has_ceiling_, l3d_options).Total();
    torch::Tensor idx;
    if (walls || planes) {
      torch::NoGradGuard g;
      idx = (select & (s.semantics.argmax(1) == kWall)).nonzero().squeeze(1);
    }
    if (planes && o.wall_planes)
      out["wall_plane"] = o.lambda * o.lambda_wall_planes *
                          WallPlaneLoss3d(s.means.index_select(0, idx), SurfelNormals(s.quats.index_select(0, idx)),
                                          WallPlaneTensor(wall_planes_, s.means.scalar_type()),
                                          o.wall_directions_assign_deg);
    if (walls) {
      std::vector<float> d;
      for (const auto& e : wall_directions_) d.insert(d.end(), {float(e.x()), float(e.y()), float(e.z())});
      const torch::Tensor dirs =
          torch::tensor(d).view({static_cast<int64_t>(wall_directions_.size()), 3}).to(s.quats.dtype());
      out["wall_dir"] = o.lambda_wall_directions *
                        WallDirectionLoss(SurfelNormals(s.quats.index_select(0, idx)), dirs, o.wall_directions_assign_deg);
    }
  }
  if (planes && o.wall_planes_2d) {
    torch::Tensor wall;
    {
      torch::NoGradGuard g;
      wall = (maps.semantics.argmax(2) == kWall) & (maps.alpha > 0.5);
    }
    const torch::Tensor world = WallPlaneTensor(wall_planes_, maps.depth.scalar_type());
    out["wall_plane_2d"] =
        o.lambda * o.lambda_wall_planes_2d *
        WallPlaneLoss2d(DepthToCameraPoints(maps.depth, camera.intrinsics), maps.normal, wall,
                        WallPlanesInCamera(world, camera.cam_from_world.rotation, camera.cam_from_world.translation),
                        o.wall_directions_assign_deg, o.wall_plane_depth_tolerance ? depth_tolerance_ : 0.0);
  }
  if (L2dActive(it)) {
    const torch::Tensor g = GravityInCamera(st, camera.cam_from_world.rotation);
    out["l2d"] = o.lambda * Structure2dLoss(maps.normal, maps.surface_normal, maps.semantics, g, o.lambda_wall_2d,
                                            o.lambda_horizontal_2d);
  }
  return out;
}

void StructurePrior::Save(torch::serialize::OutputArchive& a) const {
  params_.Save(a);
  a.write("structure/has_ceiling", torch::tensor(static_cast<int64_t>(has_ceiling_)));
  a.write("structure/measured", torch::tensor({static_cast<int64_t>(floor_measured_), static_cast<int64_t>(ceiling_measured_)}));
  std::vector<double> d;
  for (const auto& e : wall_directions_) d.insert(d.end(), {e.x(), e.y(), e.z()});
  a.write("structure/wall_directions",
          torch::tensor(d, torch::kFloat64).view({static_cast<int64_t>(wall_directions_.size()), 3}));
  std::vector<double> p;
  for (const auto& e : wall_planes_)
    p.insert(p.end(), {e.normal.x(), e.normal.y(), e.normal.z(), e.offset, e.tolerance, e.support});
  a.write("structure/wall_planes",
          torch::tensor(p, torch::kFloat64).view({static_cast<int64_t>(wall_planes_.size()), 6}));
}

void StructurePrior::Load(torch::serialize::InputArchive& a) {
  if (!Adam::Saved(a, kParam)) {
    LogWarning("the checkpoint has no Atlanta structure (older run): initialising it");
    Initialize();
    return;
  }
  params_.Load(a);
  has_ceiling_ = ReadTensor(a, "structure/has_ceiling").item<int64_t>() != 0;
  c10::IValue measured;
  floor_measured_ = ceiling_measured_ = false;
  if (a.try_read("structure/measured", measured)) {  // older checkpoints lack it: the re-fit treats both as missing
    const torch::Tensor m = measured.toTensor();
    floor_measured_ = m[0].item<int64_t>() != 0;
    ceiling_measured_ = m[1].item<int64_t>() != 0;
  }
  const torch::Tensor d = ReadTensor(a, "structure/wall_directions").to(torch::kFloat64).contiguous();
  wall_directions_.clear();
  for (int64_t i = 0; i < d.size(0); ++i)
    wall_directions_.emplace_back(d[i][0].item<double>(), d[i][1].item<double>(), d[i][2].item<double>());
  wall_planes_.clear();
  c10::IValue planes;
  if (a.try_read("structure/wall_planes", planes)) {  // older checkpoints lack it: re-clustered when due
    const torch::Tensor t = planes.toTensor().to(torch::kFloat64).contiguous();
    auto acc = t.accessor<double, 2>();
    for (int64_t i = 0; i < t.size(0); ++i) {
      WallPlane e;
      e.normal = Eigen::Vector3d(acc[i][0], acc[i][1], acc[i][2]);
      e.offset = acc[i][3], e.tolerance = acc[i][4], e.support = acc[i][5];
      wall_planes_.push_back(e);
    }
  }
  source_ = "checkpoint";
}

std::vector<std::string> StructurePrior::Describe() const {
  const StructureOptions& o = options_.structure;
  std::vector<std::string> lines;
  std::string off;
  if (!o.enabled) off = "off (structure.enabled=false)";
  else if (dataset_.NumWithSemantics() == 0) off = "off (no frame has semantic priors: no floor/wall/ceiling labels)";
  auto line = [&](const std::string& name, bool on, const std::string& why_off, const std::string& detail) {
    lines.push_back(name + ": " + (!off.empty() ? off : on ? "on" + detail : why_off));
  };
  const int start = options_.At(o.start);
  line("structure L3D", o.l3d, "off (structure.l3d=false)",
       StrCat(", from it ", start + 1, has_ceiling_ ? "" : "; ceiling terms off (no ceiling: outdoor mode)"));
  line("structure L2D", o.l2d, "off (structure.l2d=false)",
       StrCat(", from it ", std::max(start, options_.At(o.l2d_from)) + 1));
  line("structure re-fit", o.refit, "off (structure.refit=false)",
       StrCat(" at it ", RefitIteration(), o.update_full ? " (normal and offsets)" : " (offsets; normal kept)",
              o.refit_only_missing ? StrCat("; only planes not measured at the start (floor ",
                                            floor_measured_ ? "measured" : "missing", ", ceiling ",
                                            ceiling_measured_ ? "measured" : "missing", ")")
                                   : std::string()));
  const std::array<bool, 5> learned = Learned();
  const bool learns = learned[0] || learned[4];
  line("structure planes learnable", o.learnable && !o.planes_from_render,
       o.planes_from_render ? "off (structure.planes_from_render: the offsets follow the rendered surface)"
                            : "off (structure.learnable=false: fixed at the estimate)",
       o.learn_measured_planes
           ? StrCat(", lr ", o.lr.init, " -> ", o.lr.final, " from it ", start + 1)
           : StrCat(" for the planes not measured at the start (structure.learn_measured_planes=false): gravity and floor ",
                    learned[0] ? "learned" : "held", has_ceiling_ ? StrCat(", ceiling ", learned[4] ? "learned" : "held") : "",
                    learns ? StrCat(", lr ", o.lr.init, " -> ", o.lr.final, " from it ", start + 1) : std::string()));
  line("structure planes from the rendered surface", o.planes_from_render, "off (structure.planes_from_render=false)",
       StrCat(": floor", has_ceiling_ ? " and ceiling" : "", " offsets from ", kWallClusterViews,
              " rendered training views at it ", RefitIteration(), " and every ",
              std::max(1, options_.At(o.wall_directions_interval)), " its; gravity kept"));
  line("structure wall directions", o.wall_directions, "off (structure.wall_directions=false)",
       StrCat(", clustered from it ", RefitIteration(), " every ", std::max(1, options_.At(o.wall_directions_interval)),
              " its"));
  line("structure wall planes", o.wall_planes || o.wall_planes_2d,
       "off (structure.wall_planes=false, structure.wall_planes_2d=false)",
       StrCat(o.wall_planes ? " (3D" : " (", o.wall_planes && o.wall_planes_2d ? ", " : "", o.wall_planes_2d ? "2D" : "",
              "), clustered with the wall directions"));
  return lines;
}

void WriteRawStructure(const std::filesystem::path& path, const std::array<double, 5>& r) {
  std::ostringstream out;
  out << std::setprecision(10) << r[0] << " " << r[1] << " " << r[2] << " " << r[3] << " " << r[4] << "\n";
  WriteTextFileDurable(path, out.str());
}

}  // namespace atlasgs
