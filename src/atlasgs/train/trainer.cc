#include "atlasgs/train/trainer.h"

#include <algorithm>
#include <cmath>
#include <chrono>
#include <sstream>

#include "atlasgs/atlanta/floor_refine.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/scene/frame_priors.h"
#include "atlasgs/scene/point_filter.h"
#include "atlasgs/train/losses.h"
#include "atlasgs/train/sfm_depth.h"
#include "atlasgs/train/view_render.h"
#include "atlasgs/util/allocator.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/threads.h"
#include "atlasgs/util/file_io.h"
#include "atlasgs/util/serialize.h"
#include "atlasgs/util/log.h"

namespace atlasgs {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

torch::Tensor StringToTensor(const std::string& s) {
  return torch::from_blob(const_cast<char*>(s.data()), {static_cast<int64_t>(s.size())}, torch::kUInt8).clone();
}
std::string TensorToString(const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous();
  return std::string(reinterpret_cast<const char*>(c.data_ptr<uint8_t>()), c.numel());
}
torch::Tensor IntsToTensor(const std::vector<int>& v) {
  return torch::tensor(std::vector<int64_t>(v.begin(), v.end()), torch::kInt64);
}
std::vector<int> TensorToInts(const torch::Tensor& t) {
  std::vector<int> v;
  for (int64_t i = 0; i < t.numel(); ++i) v.push_back(static_cast<int>(t[i].item<int64_t>()));
  return v;
}

// The prior cloud's grid: the growth's middle level (level 1 of anchor_growth.h), voxel x
// init_factor / hierarchy_factor.
PriorCloudOptions PriorCloudOptionsFor(const TrainOptions& t) {
  PriorCloudOptions o;
  o.stride_px = t.init.prior_stride_px;
  o.cell_size = t.anchor.voxel_size * t.growth.init_factor / t.growth.hierarchy_factor;
  return o;
}

}  // namespace

void SplitViews(int n, bool eval, int llffhold, std::vector<int>* train, std::vector<int>* test) {
  train->clear();
  test->clear();
  for (int i = 0; i < n; ++i) (eval && i % llffhold == 0 ? test : train)->push_back(i);
}

std::vector<std::pair<std::string, double>> StepTimings::Milliseconds() const {
  return {{"structure", 1e3 * structure},
          {"decode_forward", 1e3 * decode},
          {"raster_forward", 1e3 * raster_forward},
          {"maps_forward", 1e3 * (render - raster_forward)},
          {"losses_forward", 1e3 * losses},
          {"losses_backward", 1e3 * losses_backward},
          {"raster_backward", 1e3 * raster_backward},
          {"decode_backward", 1e3 * decode_backward},
          {"gradient_check", 1e3 * gradient_check},
          {"growth_stats", 1e3 * growth_stats},
          {"densify", 1e3 * densify},
          {"adam", 1e3 * optimizer}};
}

Trainer::Trainer(TrainOptions options, const Dataset& dataset)
    : options_(std::move(options)), dataset_(dataset) {
  options_.Validate();
  // num_threads bounds the whole process, not only the rasterizer: torch's intra-op pool (the MLPs,
  // the losses, autograd) and OpenMP would otherwise still use every core, and two runs set to one
  // thread each on a 2-core machine ran four busy threads.
  ConfigureThreads(options_.num_threads);
  ATLASGS_CHECK(!dataset_.frames.empty(), dataset_.root.string(), ": dataset has no frames");
  for (const auto& f : dataset_.frames)
    ATLASGS_CHECK(f.HasImage(), dataset_.root.string(), ": frame ", f.name, " has no image loaded");
  SplitViews(static_cast<int>(dataset_.frames.size()), options_.eval, options_.llffhold, &train_views_, &test_views_);
  ATLASGS_CHECK(!train_views_.empty(), dataset_.root.string(), ": no training views");
  camera_extent_ = std::max(dataset_.CameraExtent(), 1e-6);
  // The anchor budget's default scales with the training pixels (anchor_growth.h).
  TrainOptions driver_options = options_;
  if (driver_options.growth.max_anchors < 0) {
    double pixels = 0;
    for (int v : train_views_)
      pixels += static_cast<double>(dataset_.frames[v].camera.intrinsics.width) * dataset_.frames[v].camera.intrinsics.height;
    driver_options.growth.max_anchors = static_cast<int64_t>(pixels / driver_options.growth.pixels_per_anchor);
  }
  anchor_budget_ = driver_options.growth.max_anchors;
  driver_ = MakeModelDriver(driver_options, camera_extent_);
  structure_ = std::make_unique<StructurePrior>(options_, dataset_);
  exposure_ = ExposureCompensation(options_.exposure, static_cast<int>(dataset_.frames.size()), train_views_);
  sky_masks_ = SkyMasks(dataset_, options_.sky);
  sky_ = SkyBackground(options_.sky, dataset_, sky_masks_, train_views_);
  rng_.seed(options_.seed);
  if (options_.loss.sfm_depth || options_.init.prior_points || options_.init.drop_depth_outliers ||
      options_.structure.prior_planes)
    AnchorDepthPriors();
}

DepthAnchoringOptions DepthAnchoringOptionsFor(const TrainOptions& t) {
  DepthAnchoringOptions o;
  o.min_points = t.loss.sfm_depth_min_points;
  o.propagate = t.loss.sfm_depth_propagate;
  o.consensus_rounds = t.loss.sfm_depth_consensus;
  o.smooth_map = t.loss.sfm_depth_smooth_map;
  return o;
}

void Trainer::AnchorDepthPriors(const std::vector<std::vector<DepthSample>>* floor_samples) {
  const DepthAnchoringOptions o = DepthAnchoringOptionsFor(options_);
  const auto start = std::chrono::steady_clock::now();
  anchoring_ = atlasgs::AnchorDepthPriors(dataset_, train_views_, o, floor_samples);
  ReleaseFreeHeapMemory();  // the anchoring's back-projections and projected pools, between the frames' maps
  structure_->SetDepthTolerance(anchoring_.relative_tolerance);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  int64_t plane_samples = 0;
  if (floor_samples)
    for (const auto& f : *floor_samples) plane_samples += static_cast<int64_t>(f.size());
  LogInfo("depth anchoring", floor_samples ? StrCat(" with ", plane_samples, " samples of the floor plane") : "", ": ",
          anchoring_.Summary(), " (", std::lround(seconds * 10) / 10.0, " s",
          o.consensus_rounds > 0 ? StrCat(", ", o.consensus_rounds, " consensus rounds") : std::string(), ")");
}

void Trainer::RefineFloorFromImages() {
  AtlantaStructure st = structure_->Current();
  const auto start = std::chrono::steady_clock::now();
  const FloorRefineResult r = RefineFloorPlane(dataset_, train_views_, st.gravity_normal, st.floor_offset);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!r.applied) {
    LogWarning("structure: the floor is kept as estimated; the images did not refine it (", r.note, ")");
    return;
  }
  if (st.has_ceiling) {
    // The ceiling was measured on its own points: it keeps its point above the cameras' mean centre.
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (int v : train_views_) centre += dataset_.frames[v].camera.Center() / train_views_.size();
    const Eigen::Vector3d above = centre + (st.ceiling_offset - st.gravity_normal.dot(centre)) * st.gravity_normal;
    st.ceiling_offset = r.up.dot(above);
  }
  st.gravity_normal = r.up;
  st.floor_offset = r.offset;
  structure_->Set(st);
  LogInfo("structure: floor refined from the images (", seconds, " s): ", r.note, ": n_g = (", r.up.x(), ", ",
          r.up.y(), ", ", r.up.z(), "), d_f = ", r.offset);
}

void Trainer::AnchorDepthPriorsWithFloor(const Eigen::Vector3d& up, double floor_offset) {
  const int min_points = options_.loss.sfm_depth_min_points;
  anchoring_floor_ = Eigen::Vector4d(up.x(), up.y(), up.z(), floor_offset);
  std::vector<std::vector<DepthSample>> samples(dataset_.frames.size());
  for (int v : train_views_) {
    // As many plane samples as the frame has SfM samples (at least min_points): one more source.
    const int own = static_cast<int>(SfmDepthSamples(dataset_.frames[v], v, dataset_.points, nullptr).size());
    samples[v] = FloorPlaneSamples(dataset_.frames[v], up, floor_offset, kFloorSampleStridePx,
                                   std::max(own, min_points));
  }
  AnchorDepthPriors(&samples);
}

PointCloud Trainer::InitialCloud() const {
  PointCloud points;
  const PointCloud& sfm = dataset_.points;
  const bool drop = options_.init.drop_depth_outliers && !anchoring_.sfm_outlier.empty();
  for (size_t i = 0; i < sfm.size(); ++i) {
    if (drop && anchoring_.sfm_outlier[i]) continue;
    points.xyz.push_back(sfm.xyz[i]);
    if (i < sfm.rgb.size()) points.rgb.push_back(sfm.rgb[i]);
    if (sfm.HasTracks()) points.tracks.push_back(sfm.tracks[i]);
  }
  if (drop)
    LogInfo("initial cloud: left out ", sfm.size() - points.size(), " of ", sfm.size(),
            " SfM points that every anchored depth prior rejects");
  if (options_.init_filter.enabled) {
    int64_t removed = 0;
    const int64_t before = static_cast<int64_t>(points.size());
    points = RemoveStatisticalOutliers(points, options_.init_filter, &removed);
    LogInfo("initial cloud: removed ", removed, " of ", before, " points as statistical outliers (",
            options_.init_filter.neighbors, " neighbours, ", options_.init_filter.std_ratio, " sigma)");
  }
  if (options_.init.prior_points && !anchoring_.frames.empty()) {
    const PriorCloudOptions o = PriorCloudOptionsFor(options_);
    const PointCloud prior = PriorDepthCloud(dataset_, anchoring_, points.xyz, o);
    points.xyz.insert(points.xyz.end(), prior.xyz.begin(), prior.xyz.end());
    if (points.rgb.size() + prior.size() == points.xyz.size())
      points.rgb.insert(points.rgb.end(), prior.rgb.begin(), prior.rgb.end());
    points.tracks.clear();  // the prior points have none
    LogInfo("initial cloud: added ", prior.size(), " points from the anchored depth priors (one per ", o.cell_size,
            " m cell without an SfM point)");
  }
  return points;
}

void Trainer::Initialize() {
  ATLASGS_CHECK(dataset_.points.size() > 0, dataset_.root.string(), ": the initial point cloud is empty");
  const PointCloud points = InitialCloud();
  ATLASGS_CHECK(points.size() > 0, dataset_.root.string(), ": no point of the initial cloud is left");
  driver_->Initialize(points);
  if (options_.structure.prior_planes && !anchoring_.frames.empty()) {
    LabelledPoints labelled;
    labelled.xyz = PriorDepthCloud(dataset_, anchoring_, {}, PriorCloudOptionsFor(options_), &labelled.classes).xyz;
    structure_->Initialize(&labelled);
  } else {
    structure_->Initialize();
  }
  if (options_.structure.floor_photometric && structure_->floor_measured()) RefineFloorFromImages();
  anchoring_floor_.reset();
  if (options_.loss.sfm_depth_floor_plane && !anchoring_.frames.empty() && structure_->floor_measured()) {
    const AtlantaStructure st = structure_->Current();
    AnchorDepthPriorsWithFloor(st.gravity_normal, st.floor_offset);
  }
  iteration_ = 0;
  view_stack_.clear();
  rng_.seed(options_.seed);
}

RasterSettings Trainer::raster_settings() const {
  RasterSettings s;
  s.detach_semantics = options_.detach_semantics;
  s.low_pass_depth = raster_kernels::ParseLowPassDepth(options_.low_pass_depth);
  s.num_threads = options_.num_threads;
  return s;
}

std::vector<std::string> Trainer::DescribeLossTerms() const {
  const auto& l = options_.loss;
  const int n = static_cast<int>(dataset_.frames.size());
  std::vector<std::string> lines;
  auto term = [&](const char* name, bool enabled, int have, const std::string& detail) {
    std::ostringstream s;
    s << name << ": ";
    if (!enabled) s << "off (disabled in the configuration)";
    else if (have == 0) s << "off (no frame has this prior)";
    else s << "on" << (have < n ? StrCat(" (", have, "/", n, " frames have the prior)") : "") << detail;
    lines.push_back(s.str());
  };
  term("rgb", l.rgb, n,
       StrCat(exposure_.enabled() ? ", through a per-view colour transform (exposure.enabled)" : "",
              sky_.active() ? ", over a learned sky colour" : ""));
  lines.push_back(StrCat("sky: ", !options_.sky.enabled ? "off (disabled in the configuration)"
                                  : sky_.active()        ? StrCat("on, opacity kept at 0 there (", sky_.Summary(), ")")
                                                         : "off (no frame has sky pixels)"));
  term("depth prior", l.depth, dataset_.NumWithDepth(), StrCat(", from it ", options_.At(l.depth_from)));
  term("normal prior", l.normal_prior, dataset_.NumWithNormal(), "");
  term("normal consistency", l.normal_consistency, n,
       StrCat(", from it ", options_.At(l.normal_consistency_from),
              l.normal_consistency_per_surfel ? ", on each surfel by its blend weight (unnormalised rendered normal)"
                                              : ", on the normalised rendered normal"));
  term("distortion", l.distortion, n, StrCat(", from it ", options_.At(l.distortion_from)));
  term("semantics", l.semantic, dataset_.NumWithSemantics(), "");
  term("sfm-anchored depth", l.sfm_depth, dataset_.NumWithDepth(),
       StrCat(", from it ", options_.At(l.sfm_depth_from), ": ", anchoring_.Summary()));
  for (const auto& line : structure_->Describe()) lines.push_back(line);
  return lines;
}

Trainer::StepView Trainer::ViewForStep(int view, bool coarse) {
  // (A sky restored from a checkpoint may have no masks: the frames no longer show one.)
  const torch::Tensor sky = sky_.active() && view < static_cast<int>(sky_masks_.size()) ? sky_masks_[view] : torch::Tensor();
  if (!coarse) {
    if (!coarse_views_.empty()) {
      coarse_views_.clear();
      ReleaseFreeHeapMemory();
      LogInfo("coarse to fine: full resolution from iteration ", iteration_);
    }
    return {&dataset_.frames[view], sky, anchored_depth(view)};
  }
  auto found = coarse_views_.find(view);
  if (found == coarse_views_.end()) {
    const Intrinsics& full = dataset_.frames[view].camera.intrinsics;
    CoarseView c{dataset_.frames[view], {}, {}};
    DownscaleFrame(c.frame, options_.coarse_factor);
    const Intrinsics& k = c.frame.camera.intrinsics;
    if (sky.defined()) c.sky = ResizeMask(sky, k.width, k.height);
    if (const torch::Tensor target = anchored_depth(view); target.defined())
      c.anchored_depth = ResizeDepth(target, k.width, k.height);
    if (coarse_views_.empty())
      LogInfo("coarse to fine: iterations up to ", options_.At(options_.coarse_until), " at 1/", options_.coarse_factor,
              " resolution (", full.width, "x", full.height, " -> ", k.width, "x", k.height, ")");
    found = coarse_views_.emplace(view, std::move(c)).first;
  }
  return {&found->second.frame, found->second.sky, found->second.anchored_depth};
}

int Trainer::NextView() {
  if (view_stack_.empty()) {
    view_stack_ = train_views_;
    std::shuffle(view_stack_.begin(), view_stack_.end(), rng_);
  }
  const int v = view_stack_.back();
  view_stack_.pop_back();
  return v;
}

StepReport Trainer::Step() {
  ATLASGS_CHECK(!Done(), "training already finished (", options_.iterations, " iterations)");
  ++iteration_;
  const int it = iteration_;
  const double progress = static_cast<double>(it) / options_.iterations;
  StepReport rep;
  rep.iteration = it;
  driver_->Prepare(it);
  structure_->Prepare(it);
  exposure_.Prepare(progress);
  sky_.Prepare(progress);
  const auto t_structure = Clock::now();
  if (const std::string line = structure_->Update(it, *driver_, {driver_.get(), train_views_, raster_settings()});
      !line.empty()) {
    LogInfo(line);
    const auto raw = structure_->Raw();
    rep.structure.assign(raw.begin(), raw.end());
  }
  const int view = NextView();
  rep.view = view;
  const StepView step_view = ViewForStep(view, Coarse(it));
  const Frame& frame = *step_view.frame;
  rep.width = frame.camera.intrinsics.width;
  rep.height = frame.camera.intrinsics.height;
  const auto& l = options_.loss;

  auto t0 = Clock::now();
  rep.timings.structure = Seconds(t_structure, t0);
  TakeRasterProfile();  // the structure update's renders are not this view's
  const DecodedSurfels surfels = driver_->DecodeForView(frame.camera);
  auto t1 = Clock::now();
  rep.timings.decode = Seconds(t0, t1);
  rep.surfels = surfels.size();
  rep.anchors = driver_->NumPrimitives();

  if (surfels.size() > 0) {
    const ViewMaps maps = RenderView(surfels, frame.camera, raster_settings());
    auto t2 = Clock::now();
    rep.timings.render = Seconds(t1, t2);

    torch::Tensor loss = torch::zeros({});
    auto add = [&](const char* name, double weight, const torch::Tensor& value) {
      if (weight == 0) return;
      loss = loss + weight * value;
      rep.terms[name] = weight * value.item<double>();
    };
    const torch::Tensor color = exposure_.Apply(view, sky_.Composite(maps.color, maps.alpha, frame.camera));
    // Sky pixels: opacity to 0, and no normal term pulls surfels into them.
    const torch::Tensor& sky = step_view.sky;
    const torch::Tensor keep = sky.defined() ? (1 - sky).unsqueeze(-1) : torch::Tensor();
    if (sky.defined()) add("sky", options_.sky.lambda, SkyBackground::OpacityLoss(maps.alpha, sky));
    const torch::Tensor image = frame.Image();  // decoded from 8 bits once per step
    if (l.rgb) add("rgb", 1.0, RgbLoss(color, image, l.lambda_dssim));
    // Pixels where a depth target is positive and the frame's mask (if any) keeps them.
    auto depth_mask = [&](const torch::Tensor& target) {
      torch::Tensor mask = target > 0;
      if (frame.HasMask()) mask = mask & (frame.Mask() > 0);
      return mask;
    };
    if (l.depth && frame.HasDepth() && it > options_.At(l.depth_from)) {
      const torch::Tensor prior = frame.Depth();
      add("depth", l.lambda_depth,
          ScaleShiftInvariantDepthLoss(maps.depth, prior, depth_mask(prior), l.depth_grad_alpha, l.depth_scales));
    }
    if (const torch::Tensor& target = step_view.anchored_depth;
        l.sfm_depth && it > options_.At(l.sfm_depth_from) && target.defined())
      add("sfm_depth", l.lambda_sfm_depth, AnchoredDepthLoss(maps.depth, target, depth_mask(target)));
    if (l.normal_prior && frame.HasNormal()) {
      const torch::Tensor prior = frame.Normal();
      add("normal_prior", l.NormalPriorWeight(progress),
          NormalPriorLoss(sky.defined() ? prior * keep : prior, maps.normal, maps.surface_normal,
                          l.normal_prior_surface_weight));
    }
    if (l.normal_consistency && it > options_.At(l.normal_consistency_from)) {
      const torch::Tensor rendered = l.normal_consistency_per_surfel ? maps.raw.normal : maps.normal;
      const torch::Tensor masked = sky.defined() ? rendered * keep : rendered;
      add("normal_consistency", l.lambda_normal_consistency,
          l.normal_consistency_per_surfel ? PerSurfelNormalConsistencyLoss(masked, maps.surface_normal, maps.alpha)
                                          : NormalConsistencyLoss(masked, maps.surface_normal));
    }
    if (l.distortion && it > options_.At(l.distortion_from))
      add("distortion", l.lambda_distortion, maps.distortion.mean());
    if (l.semantic && frame.HasSemantics() && it > options_.At(l.semantic_from))
      add("semantic", l.lambda_semantic, SemanticLoss(maps.semantics, frame.SemanticProb(), frame.SemanticConf()));
    for (const auto& [name, value] : structure_->Losses(it, surfels, maps, frame.camera)) add(name.c_str(), 1.0, value);
    auto t3 = Clock::now();
    rep.timings.losses = Seconds(t2, t3);
    const RasterProfile forward = TakeRasterProfile();
    rep.timings.raster_forward = forward.forward_seconds;
    rep.pixel_pairs = forward.forward_pairs;
    rep.loss = loss.item<double>();
    rep.psnr = Psnr(color.detach(), image);
    for (const auto& [name, value] : rep.terms) {
      if (!std::isfinite(value)) {
        rep.skipped = "loss term " + name;
        break;
      }
    }
    auto t4 = t3;
    if (rep.skipped.empty() && loss.requires_grad()) {
      loss.backward();
      t4 = Clock::now();
      rep.skipped = NonFiniteGradient();
    }
    if (const RasterProfile backward = TakeRasterProfile(); backward.backward_calls > 0) {
      rep.timings.losses_backward = Seconds(t3, backward.first_backward_start);
      rep.timings.raster_backward = backward.backward_seconds;
      rep.timings.decode_backward = Seconds(backward.last_backward_end, t4);
    }
    const auto t_check = Clock::now();
    rep.timings.gradient_check = Seconds(t4, t_check);

    if (rep.skipped.empty()) {
      if (sky.defined()) {  // surfels centred on the sky do not drive growth
        RenderOutput raw = maps.raw;
        raw.radii = raw.radii.masked_fill(SurfelsOverSky(surfels.means, frame.camera, sky), 0);
        driver_->Accumulate(it, surfels, raw);
      } else {
        driver_->Accumulate(it, surfels, maps.raw);
      }
    }
    rep.timings.growth_stats = Seconds(t_check, Clock::now());
  } else {
    LogWarning("iteration ", it, ": no surfel is visible from view ", frame.name);
  }

  auto t5 = Clock::now();
  if (driver_->Densify(it, rng_)) {
    rep.densified = true;
    rep.anchors = driver_->NumPrimitives();
  }
  auto t6 = Clock::now();
  rep.timings.densify = Seconds(t5, t6);
  CountBadStep(rep, frame);
  if (it < options_.iterations && rep.skipped.empty()) {  // the reference takes no step at the last iteration
    driver_->params().Step();
    structure_->Step();
    exposure_.Step();
    sky_.params().Step();
  }
  driver_->params().ZeroGrad();
  structure_->params().ZeroGrad();
  exposure_.params().ZeroGrad();
  sky_.params().ZeroGrad();
  rep.timings.optimizer = Seconds(t6, Clock::now());
  return rep;
}

std::string Trainer::NonFiniteGradient() {
  for (const Adam* params : {&driver_->params(), &structure_->params(), &exposure_.params(), &sky_.params()}) {
    const std::string name = params->FirstNonFiniteGradient();
    if (!name.empty()) return "gradient of " + name;
  }
  return "";
}

void Trainer::CountBadStep(StepReport& rep, const Frame& frame) {
  if (rep.skipped.empty()) {
    consecutive_bad_steps_ = 0;
  } else {
    ++bad_steps_;
    ++consecutive_bad_steps_;
    LogWarning("iteration ", rep.iteration, " (view ", frame.name, "): non-finite ", rep.skipped, "; step skipped");
    ATLASGS_CHECK(consecutive_bad_steps_ < options_.max_bad_steps, "training diverged: ", consecutive_bad_steps_,
                  " steps in a row with a non-finite loss or gradient (the last at iteration ", rep.iteration,
                  ", view ", frame.name, ": ", rep.skipped, "); the last good checkpoint is kept (max_bad_steps)");
  }
  rep.skipped_total = bad_steps_;
}

void Trainer::SaveCheckpoint(const std::filesystem::path& path) const {
  torch::serialize::OutputArchive a;
  driver_->Save(a);
  structure_->Save(a);
  exposure_.Save(a);
  sky_.Save(a);
  a.write("trainer/iteration", torch::tensor(static_cast<int64_t>(iteration_)));
  std::ostringstream rng_state;
  rng_state << rng_;
  a.write("trainer/rng", StringToTensor(rng_state.str()));
  a.write("trainer/view_stack", IntsToTensor(view_stack_));
  a.write("trainer/options", StringToTensor(ToJson(options_).dump()));
  if (anchoring_floor_)  // the plane the depth targets were anchored with, to anchor them again on resume
    a.write("trainer/anchoring_floor", torch::tensor({anchoring_floor_->x(), anchoring_floor_->y(),
                                                      anchoring_floor_->z(), anchoring_floor_->w()}, torch::kFloat64));
  // Serialised in memory, then written with checked writes: torch's own file writer aborts the
  // process (an exception through its zip writer) when the disk fills up.
  std::ostringstream bytes;
  a.save_to(bytes);
  WriteFileBytes(path, bytes.str());
}

void Trainer::LoadCheckpoint(const std::filesystem::path& path) {
  ATLASGS_CHECK(std::filesystem::exists(path), path.string(), ": checkpoint not found");
  torch::serialize::InputArchive a;
  try {
    a.load_from(path.string());
  } catch (const c10::Error& e) {
    throw Error(StrCat(path.string(), ": not a readable atlasgs checkpoint"));
  }
  driver_->Load(a);
  structure_->Load(a);
  exposure_.Load(a);
  sky_.Load(a);
  iteration_ = static_cast<int>(ReadTensor(a, "trainer/iteration").item<int64_t>());
  std::istringstream rng_state(TensorToString(ReadTensor(a, "trainer/rng")));
  rng_state >> rng_;
  view_stack_ = TensorToInts(ReadTensor(a, "trainer/view_stack"));
  torch::Tensor floor;
  if (a.try_read("trainer/anchoring_floor", floor) && options_.loss.sfm_depth_floor_plane && !anchoring_.frames.empty()) {
    ATLASGS_CHECK(floor.numel() == 4, path.string(), ": trainer/anchoring_floor has ", floor.numel(), " values, not 4");
    const torch::Tensor f = floor.to(torch::kFloat64).contiguous();
    const double* p = f.data_ptr<double>();
    AnchorDepthPriorsWithFloor(Eigen::Vector3d(p[0], p[1], p[2]), p[3]);
  }
}

}  // namespace atlasgs
