// The optimisation loop (atlasgs-reference.md §6): one image per step in random order without
// replacement, losses with their schedules, growth statistics and anchor growing/pruning, Adam,
// progress, checkpoints that resume bit for bit, and cooperative stopping (Ctrl-C).
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "atlasgs/raster/render.h"
#include "atlasgs/scene/dataset.h"
#include "atlasgs/train/depth_anchoring.h"
#include "atlasgs/train/exposure.h"
#include "atlasgs/train/model_driver.h"
#include "atlasgs/train/sky.h"
#include "atlasgs/train/structure_prior.h"
#include "atlasgs/train/train_options.h"

namespace atlasgs {

// Wall seconds of one iteration's phases, in the order they run.
struct StepTimings {
  double structure = 0;       // structure re-fit and wall clustering (only on the iterations they are due)
  double decode = 0;          // decoding the view's surfels
  double render = 0;          // the view's maps: the rasterizer's forward and what is derived from it
  double raster_forward = 0;  // the rasterizer's part of `render`
  double losses = 0;          // the loss terms' forward
  // loss.backward(), split by raster/render.h's RasterProfile at the rasterizer's own backward:
  double losses_backward = 0, raster_backward = 0, decode_backward = 0;
  double gradient_check = 0;  // the scan for non-finite gradients
  double growth_stats = 0;    // the densification statistics of the view
  double densify = 0, optimizer = 0;

  // Every phase in milliseconds, by name, in the order they run (log.jsonl, bench train); the
  // rasterizer's part of `render` is "raster_forward", the rest "maps_forward".
  std::vector<std::pair<std::string, double>> Milliseconds() const;
};

struct StepReport {
  int iteration = 0;  // 1-based, as the reference counts
  int view = -1;
  int width = 0, height = 0;  // the size the view was rendered at (smaller in the coarse phase)
  double loss = 0, psnr = 0;
  std::map<std::string, double> terms;
  int64_t surfels = 0, anchors = 0;
  int64_t pixel_pairs = 0;  // (surfel, pixel) pairs the rasterizer's forward evaluated
  StepTimings timings;
  bool densified = false;
  std::vector<double> structure;  // the raw structure vector after a re-fit at this iteration, else empty
  // Non-empty when the step was skipped: what was not finite ("loss term depth", "gradient of
  // anchor/offsets"); no parameter, moment or densification statistic changed.
  std::string skipped;
  int64_t skipped_total = 0;  // steps skipped so far in this trainer's life
};

class Trainer {
 public:
  // `dataset` must outlive the trainer.
  Trainer(TrainOptions options, const Dataset& dataset);

  // Fresh model from the dataset's point cloud.
  void Initialize();
  const std::vector<int>& train_views() const { return train_views_; }
  // Metric depth target of a frame (loss.sfm_depth), computed from its prior on each call; undefined
  // when the frame is not anchored.
  torch::Tensor anchored_depth(int frame) const {
    return frame < static_cast<int>(anchoring_.frames.size()) ? anchoring_.frames[frame].Target(dataset_.frames[frame])
                                                              : torch::Tensor();
  }
  const DepthAnchoring& depth_anchoring() const { return anchoring_; }
  const std::vector<int>& test_views() const { return test_views_; }
  int iteration() const { return iteration_; }
  bool Done() const { return iteration_ >= options_.iterations; }
  // The model being trained (anchors or explicit surfels), behind one interface.
  const ModelDriver& model() const { return *driver_; }
  ModelDriver& model() { return *driver_; }
  const TrainOptions& options() const { return options_; }
  // The Atlanta structure being learned (atlasgs-reference.md §5).
  const StructurePrior& structure() const { return *structure_; }
  RasterSettings raster_settings() const;
  // The learned sky behind the surfels (inactive without sky pixels) and each frame's sky mask.
  const SkyBackground& sky() const { return sky_; }
  const std::vector<torch::Tensor>& sky_masks() const { return sky_masks_; }
  int64_t anchor_budget() const { return anchor_budget_; }  // 0 = none

  // Runs iteration_ + 1.
  StepReport Step();

  // Writes the whole training state to `path` (in place: CheckpointStore supplies a temporary name).
  void SaveCheckpoint(const std::filesystem::path& path) const;
  void LoadCheckpoint(const std::filesystem::path& path);

  // Which loss terms are active for this dataset, and why the others are off.
  std::vector<std::string> DescribeLossTerms() const;

 private:
  int NextView();
  // A training view as one step sees it: the frame, its sky mask (undefined: none) and its metric
  // depth target (undefined: not anchored), downscaled in the coarse phase (options coarse_until).
  struct StepView {
    const Frame* frame = nullptr;
    torch::Tensor sky, anchored_depth;
  };
  StepView ViewForStep(int view, bool coarse);
  // Whether iteration `it` trains at the coarse resolution.
  bool Coarse(int it) const { return options_.coarse_until > 0 && it <= options_.At(options_.coarse_until); }
  std::string NonFiniteGradient();  // "gradient of <parameter>" or ""
  // Counts a skipped step (warning; throws after max_bad_steps in a row).
  void CountBadStep(StepReport& rep, const Frame& frame);
  // The measured floor refined from the training images (structure.floor_photometric).
  void RefineFloorFromImages();
  // The anchoring again, with samples of the measured floor plane (loss.sfm_depth_floor_plane).
  void AnchorDepthPriorsWithFloor(const Eigen::Vector3d& up, double floor_offset);
  static constexpr int kFloorSampleStridePx = 8;
  // Fills anchoring_ (loss.sfm_depth, init.prior_points, init.drop_depth_outliers), with the floor
  // plane's samples (per dataset frame) in the fits when given.
  void AnchorDepthPriors(const std::vector<std::vector<DepthSample>>* floor_samples = nullptr);
  PointCloud InitialCloud() const;

  TrainOptions options_;
  const Dataset& dataset_;
  std::unique_ptr<ModelDriver> driver_;
  std::unique_ptr<StructurePrior> structure_;
  ExposureCompensation exposure_;  // per-view colour transforms of the RGB loss (exposure.enabled)
  std::vector<torch::Tensor> sky_masks_;  // per frame, undefined = no sky (train/sky.h)
  SkyBackground sky_;
  int64_t anchor_budget_ = 0;
  std::vector<int> train_views_, test_views_, view_stack_;
  // The coarse phase's downscaled views, made on first use and freed when the phase ends.
  struct CoarseView {
    Frame frame;
    torch::Tensor sky, anchored_depth;
  };
  std::map<int, CoarseView> coarse_views_;
  std::optional<Eigen::Vector4d> anchoring_floor_;  // (up, d_f) of the floor-plane re-anchoring, if any
  DepthAnchoring anchoring_;  // metric depth targets per frame; empty when no option needs them
  std::mt19937_64 rng_;
  int iteration_ = 0;
  int consecutive_bad_steps_ = 0;
  int64_t bad_steps_ = 0;
  double camera_extent_ = 1;
};

// Train/test split of the reference: with eval, every llffhold-th frame (by sorted name) is a test view.
void SplitViews(int num_frames, bool eval, int llffhold, std::vector<int>* train, std::vector<int>* test);

// The depth anchoring a training with these options runs (loss.sfm_depth_min_points, _propagate,
// _consensus, _smooth_map).
DepthAnchoringOptions DepthAnchoringOptionsFor(const TrainOptions& options);

}  // namespace atlasgs
