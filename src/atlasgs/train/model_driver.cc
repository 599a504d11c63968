#include "atlasgs/train/model_driver.h"

#include "atlasgs/model/anchor_growth.h"
#include "atlasgs/model/surfel_model.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/serialize.h"

namespace atlasgs {
namespace {

double Progress(const TrainOptions& o, int it) { return static_cast<double>(it) / o.iterations; }

class AnchorDriver : public ModelDriver {
 public:
  AnchorDriver(const TrainOptions& o, double extent) : o_(o), extent_(extent), model_(AnchorOptions(o)) {}

  std::string Kind() const override { return "atlasgs"; }
  void Initialize(const PointCloud& points) override {
    model_ = AnchorModel(AnchorOptions(o_));
    model_.InitFromPoints(points.xyz);
    stats_.Reset(model_.NumAnchors(), o_.anchor.num_offsets);
  }
  void Prepare(int it) override {
    const double p = Progress(o_, it);
    const LearningRates& lr = o_.lr;
    AnchorLearningRates r;
    r.offset = lr.offset.At(p) * extent_;
    r.anchor_feat = lr.anchor_feat.At(p);
    r.anchor_sem_feat = lr.anchor_sem_feat.At(p);
    r.scaling = lr.scaling.At(p);
    r.mlp_opacity = lr.mlp_opacity.At(p);
    r.mlp_cov = lr.mlp_cov.At(p);
    r.mlp_color = lr.mlp_color.At(p);
    r.mlp_sem = lr.mlp_sem.At(p);
    model_.SetLearningRates(r);
  }
  DecodedSurfels DecodeForView(const Camera& camera) const override { return model_.DecodeForView(camera); }
  DecodedSurfels DecodeAll() const override { return model_.DecodeAll(Eigen::Vector3d::Zero()); }
  void Accumulate(int it, const DecodedSurfels& s, const RenderOutput& out) override {
    const auto& gs = o_.growth_schedule;
    if (it > o_.At(gs.stats_from) && it < o_.At(gs.densify_until)) stats_.Accumulate(s, out.radii, out.means2d.grad());
  }
  bool Densify(int it, std::mt19937_64& rng) override {
    const auto& gs = o_.growth_schedule;
    const int interval = std::max(1, o_.At(gs.interval));
    if (!(it > o_.At(gs.densify_from) && it % interval == 0 && it < o_.At(gs.densify_until))) return false;
    AnchorGrowthOptions growth = o_.growth;
    growth.interval = interval;
    GrowAndPruneAnchors(model_, stats_, growth, rng);
    return true;
  }
  Adam& params() override { return model_.params(); }
  const Adam& params() const override { return model_.params(); }
  int64_t NumPrimitives() const override { return model_.NumAnchors(); }
  void Save(torch::serialize::OutputArchive& a) const override {
    model_.Save(a);
    a.write("stats/offset_grad_accum", stats_.offset_grad_accum);
    a.write("stats/offset_visits", stats_.offset_visits);
    a.write("stats/anchor_visits", stats_.anchor_visits);
  }
  void Load(torch::serialize::InputArchive& a) override {
    model_ = AnchorModel(AnchorOptions(o_));
    model_.Load(a);
    stats_.offset_grad_accum = ReadTensor(a, "stats/offset_grad_accum");
    stats_.offset_visits = ReadTensor(a, "stats/offset_visits");
    stats_.anchor_visits = ReadTensor(a, "stats/anchor_visits");
    stats_.num_offsets = o_.anchor.num_offsets;
  }

 private:
  static AnchorModelOptions AnchorOptions(const TrainOptions& o) {
    AnchorModelOptions a = o.anchor;
    a.seed = o.seed;
    return a;
  }
  TrainOptions o_;
  double extent_;
  AnchorModel model_;
  AnchorGrowthStats stats_;
};

class SurfelDriver : public ModelDriver {
 public:
  SurfelDriver(const TrainOptions& o, double extent) : o_(o), extent_(extent), model_(SurfelOptions(o)) {}

  std::string Kind() const override { return "2dgs"; }
  void Initialize(const PointCloud& points) override {
    model_ = SurfelModel(SurfelOptions(o_));
    model_.InitFromPoints(points.xyz, points.rgb);
  }
  void Prepare(int it) override {
    const double p = Progress(o_, it);
    const LearningRates& lr = o_.lr;
    SurfelLearningRates r;
    r.position = lr.surfel_position.At(p) * extent_;
    r.features_dc = lr.surfel_color.At(p);
    r.features_rest = lr.surfel_color.At(p) / 20;  // 2DGS: SH rest at 1/20 of the DC rate
    r.opacity = lr.surfel_opacity.At(p);
    r.scaling = lr.surfel_scaling.At(p);
    r.rotation = lr.surfel_rotation.At(p);
    r.semantic = lr.surfel_semantic.At(p);
    model_.SetLearningRates(r);
    // One SH degree more every sh_degree_interval (2DGS: every 1000 of 30k iterations).
    const int every = std::max(1, o_.At(o_.surfel_schedule.sh_degree_interval));
    model_.SetActiveShDegree((it - 1) / every);
  }
  // Every surfel: the rasterizer skips the ones the camera cannot see. (Frustum culling before
  // decoding was tried and withdrawn: on random test scenes the culled render sometimes differed
  // from the full one, see the issue notes.)
  DecodedSurfels DecodeForView(const Camera& camera) const override { return model_.Decode(camera.Center()); }
  DecodedSurfels DecodeAll() const override { return model_.Decode(Eigen::Vector3d::Zero()); }
  void Accumulate(int it, const DecodedSurfels&, const RenderOutput& out) override {
    if (it < o_.At(o_.surfel_schedule.densify_until)) model_.AccumulateStats(out.radii, out.means2d.grad());
  }
  bool Densify(int it, std::mt19937_64&) override {
    const auto& s = o_.surfel_schedule;
    const int interval = std::max(1, o_.At(s.interval));
    const int reset = std::max(1, o_.At(s.opacity_reset_interval));
    bool ran = false;
    if (it < o_.At(s.densify_until)) {
      if (it > o_.At(s.densify_from) && it % interval == 0) {
        model_.DensifyAndPrune(extent_, /*prune_big=*/it > reset);
        ran = true;
      }
      if (it % reset == 0) {
        model_.ResetOpacity();
        ran = true;
      }
    }
    return ran;
  }
  Adam& params() override { return model_.params(); }
  const Adam& params() const override { return model_.params(); }
  int64_t NumPrimitives() const override { return model_.NumSurfels(); }
  void Save(torch::serialize::OutputArchive& a) const override { model_.Save(a); }
  void Load(torch::serialize::InputArchive& a) override {
    model_ = SurfelModel(SurfelOptions(o_));
    model_.Load(a);
  }

 private:
  static SurfelModelOptions SurfelOptions(const TrainOptions& o) {
    SurfelModelOptions s = o.surfels;
    s.seed = o.seed;
    return s;
  }
  TrainOptions o_;
  double extent_;
  SurfelModel model_;
};

}  // namespace

std::unique_ptr<ModelDriver> MakeModelDriver(const TrainOptions& options, double camera_extent) {
  if (options.model == "atlasgs") return std::make_unique<AnchorDriver>(options, camera_extent);
  if (options.model == "2dgs") return std::make_unique<SurfelDriver>(options, camera_extent);
  throw Error(StrCat("unknown model '", options.model, "' (atlasgs or 2dgs)"));
}

}  // namespace atlasgs
