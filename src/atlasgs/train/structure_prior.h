// The Atlanta-world structure prior during training (atlasgs-reference.md §4.3, §4.4, §5): the
// learnable 5-vector [n_raw(3), d_f, d_c] in its own Adam group (lr 0 before structure.start, then
// 0.005 -> 0.001 log-linear to the end), initialised from the dataset's structure (else estimated
// from its SfM cloud, else the estimation module's fallback), re-fitted from the model's own
// surfels at it == start, and the loss terms of one view (L_3D, L_2D, the optional true-Atlanta
// wall-direction term and the wall planes, found in the rendered wall surface). The pure loss and re-fit functions live in atlanta/; this class is the
// schedule and state glue, saved in checkpoints so that resuming stays bit for bit.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "atlasgs/atlanta/structure_estimation.h"
#include "atlasgs/atlanta/wall_planes.h"
#include "atlasgs/model/adam.h"
#include "atlasgs/scene/dataset.h"
#include "atlasgs/train/model_driver.h"
#include "atlasgs/train/train_options.h"
#include "atlasgs/train/view_render.h"

namespace atlasgs {

// What the wall-plane clustering renders: the model, the training views, the raster settings.
struct WallViews {
  const ModelDriver* model = nullptr;
  std::vector<int> views;
  RasterSettings settings;
};

class StructurePrior {
 public:
  // `dataset` must outlive the prior.
  StructurePrior(const TrainOptions& options, const Dataset& dataset);

  // Initial structure (fresh run); logs where it came from. `supplement` (may be null): labelled
  // points of the anchored depth priors, for a floor or ceiling the SfM cloud lacks (structure.prior_planes).
  void Initialize(const LabelledPoints* supplement = nullptr);
  // Replaces the value (normal normalised) and resets the Adam moments.
  void Set(const AtlantaStructure& structure);
  AtlantaStructure Current() const;      // unit normal; ceiling_offset 0 without a ceiling
  bool floor_measured() const { return floor_measured_; }  // by RANSAC on floor points at the start
  std::array<double, 5> Raw() const;     // the learnable vector as the reference stores it (structure.txt)
  const std::string& source() const { return source_; }
  const std::vector<Eigen::Vector3d>& wall_directions() const { return wall_directions_; }
  const std::vector<WallPlane>& wall_planes() const { return wall_planes_; }

  bool Enabled() const;                  // enabled and the dataset has semantic priors
  int RefitIteration() const;            // it == this: re-fit (structure.start, >= 1)
  bool L3dActive(int it) const;
  bool L2dActive(int it) const;
  bool WallDirectionsActive(int it) const;
  bool WallPlanesActive(int it) const;
  // The anchored depth targets' relative uncertainty (DepthAnchoring::relative_tolerance): with
  // structure.wall_plane_depth_tolerance the 2D wall-plane term also takes pixels within this
  // fraction of their depth of a plane.
  void SetDepthTolerance(double relative) { depth_tolerance_ = relative; }

  // Learning rate of iteration `it`.
  void Prepare(int it);
  // Before the step of `it`: the re-fit at RefitIteration() and the wall-direction clustering when
  // due, from all surfels of the model (the wall planes: from up to kWallClusterViews of `views`
  // rendered). Returns a log line ("" when nothing ran).
  std::string Update(int it, const ModelDriver& model, const WallViews& views);
  // Weighted loss terms of `it` on one rendered view, by name ("l3d", "l2d", "wall_dir", "wall_plane",
  // "wall_plane_2d").
  std::map<std::string, torch::Tensor> Losses(int it, const DecodedSurfels& surfels, const ViewMaps& maps,
                                              const Camera& camera) const;

  // The Adam step of the structure; with structure.learn_measured_planes=false the gradient of the
  // planes measured at the start (gravity and floor offset; ceiling offset) is zeroed first, so only
  // the planes the start did not measure are learned.
  void Step();
  // Which of the 5 raw components the optimiser may move ([n_raw(3), d_f, d_c]).
  std::array<bool, 5> Learned() const;

  Adam& params() { return params_; }
  const Adam& params() const { return params_; }
  void Save(torch::serialize::OutputArchive& archive) const;
  // A checkpoint without a structure (older runs) re-initialises it, with a warning.
  void Load(torch::serialize::InputArchive& archive);

  // One line per structure term: on (from which iteration) or why it is off.
  std::vector<std::string> Describe() const;

 private:
  static constexpr int kWallClusterViews = 16, kWallClusterStride = 2;  // views rendered, pixel stride
  static constexpr int kMinHorizontalPlaneRows = 100;  // rendered floor/ceiling pixels a plane needs
  // The rendered surface of up to kWallClusterViews training views (alpha > 0.5, depth > 0, every
  // kWallClusterStride-th pixel): world points, world normals, pixel sides z / sqrt(fx fy), labels
  // (argmax); Select() adds the pixels' surface areas, capped per class.
  struct RenderedSurface {
    torch::Tensor points, normals, sides, labels, areas;
    RenderedSurface Select(int label) const;
  };
  RenderedSurface RenderSurface(const WallViews& views) const;
  void ClusterWalls(const DecodedSurfels& all, const RenderedSurface& surface);
  // structure.planes_from_render: the floor (and ceiling) offsets from `surface`; a log fragment.
  std::string FollowRenderedPlanes(const RenderedSurface& surface);
  bool ClusteringWalls() const;  // a wall-direction or wall-plane term is on

  TrainOptions options_;
  const Dataset& dataset_;
  Adam params_;  // "structure": [5] float32
  bool has_ceiling_ = true;
  // Which planes the initial estimate measured (floor RANSAC; ceiling from points): with
  // structure.refit_only_missing the re-fit leaves them alone.
  bool floor_measured_ = false, ceiling_measured_ = false;
  std::vector<Eigen::Vector3d> wall_directions_;
  std::vector<WallPlane> wall_planes_;
  double depth_tolerance_ = 0;
  std::string source_ = "default [0, 0, 1, 0, 0]";
};

// Writes the raw 5-vector "nx ny nz d_f d_c" (the reference's structure.txt format) atomically.
void WriteRawStructure(const std::filesystem::path& path, const std::array<double, 5>& raw);

}  // namespace atlasgs
