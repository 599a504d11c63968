// The trainer's view of a model: the anchor model (AtlasGS) or explicit surfels (2DGS baseline).
// A driver owns the model, its learning-rate schedule, its statistics and its densification
// schedule, so the training loop is the same for both.
#pragma once

#include <memory>
#include <random>
#include <string>

#include "atlasgs/model/adam.h"
#include "atlasgs/model/anchor_model.h"
#include "atlasgs/raster/render.h"
#include "atlasgs/scene/dataset.h"
#include "atlasgs/train/train_options.h"

namespace atlasgs {

class ModelDriver {
 public:
  virtual ~ModelDriver() = default;
  virtual std::string Kind() const = 0;
  virtual void Initialize(const PointCloud& points) = 0;
  // Learning rates (and SH degree) for iteration `it` (1-based).
  virtual void Prepare(int it) = 0;
  virtual DecodedSurfels DecodeForView(const Camera& camera) const = 0;
  // Every surfel of the model, no view culling (colours for an arbitrary viewpoint): structure re-fit.
  virtual DecodedSurfels DecodeAll() const = 0;
  // Growth/densification statistics from one rendered view, after backward.
  virtual void Accumulate(int it, const DecodedSurfels& surfels, const RenderOutput& out) = 0;
  // Densification step of iteration `it` if the schedule has one; true if it ran.
  virtual bool Densify(int it, std::mt19937_64& rng) = 0;
  virtual Adam& params() = 0;
  virtual const Adam& params() const = 0;
  virtual int64_t NumPrimitives() const = 0;  // anchors or surfels
  virtual void Save(torch::serialize::OutputArchive& archive) const = 0;
  virtual void Load(torch::serialize::InputArchive& archive) = 0;
};

std::unique_ptr<ModelDriver> MakeModelDriver(const TrainOptions& options, double camera_extent);

}  // namespace atlasgs
