#include "atlasgs/model/anchor_model.h"

#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/PointCloud.h>

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "atlasgs/model/frustum.h"
#include "atlasgs/model/fused_decode.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/serialize.h"

namespace atlasgs {
namespace {

constexpr const char* kMlpNames[4] = {"mlp_opacity", "mlp_cov", "mlp_color", "mlp_sem"};

struct VoxelKeyHash {
  size_t operator()(const std::array<int64_t, 3>& k) const {
    return static_cast<size_t>(k[0] * 73856093LL ^ k[1] * 19349663LL ^ k[2] * 83492791LL);
  }
};

}  // namespace

const char* const AnchorModel::kAnchorParams[4] = {"offset", "anchor_feat", "anchor_sem_feat", "scaling"};

void AnchorModelOptions::Validate() const {
  ATLASGS_CHECK(voxel_size > 0, "model.voxel_size must be > 0, got ", voxel_size);
  ATLASGS_CHECK(num_offsets > 0, "model.num_offsets must be > 0");
  ATLASGS_CHECK(feature_dim > 0 && semantic_dim > 0 && hidden_dim > 0, "model feature/hidden sizes must be > 0");
  ATLASGS_CHECK(min_scale >= 0, "model.min_scale must be >= 0");
}

torch::Tensor VoxelizePoints(const std::vector<Eigen::Vector3d>& points, double voxel_size) {
  std::unordered_set<std::array<int64_t, 3>, VoxelKeyHash> seen;
  std::vector<float> out;
  for (const auto& p : points) {
    std::array<int64_t, 3> k;
    for (int i = 0; i < 3; ++i) k[i] = static_cast<int64_t>(std::llround(p[i] / voxel_size));
    if (!seen.insert(k).second) continue;
    for (int i = 0; i < 3; ++i) out.push_back(static_cast<float>(k[i] * voxel_size));
  }
  return torch::from_blob(out.data(), {static_cast<int64_t>(out.size() / 3), 3}, torch::kFloat32).clone();
}

AnchorModel::AnchorModel(AnchorModelOptions options) : options_(options) {
  options_.Validate();
  anchors_ = torch::zeros({0, 3});
}

void AnchorModel::AddMlp(const std::string& name, int in, int out, bool opacity_init) {
  const int h = options_.hidden_dim;
  // PyTorch's nn.Linear default: U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weight and bias.
  auto uniform = [](int rows, int cols, int fan_in) {
    const double b = 1.0 / std::sqrt(static_cast<double>(fan_in));
    return cols ? torch::empty({rows, cols}).uniform_(-b, b) : torch::empty({rows}).uniform_(-b, b);
  };
  torch::Tensor w1 = uniform(h, in, in), b1 = uniform(h, 0, in);
  torch::Tensor w2 = uniform(out, h, h), b2 = uniform(out, 0, h);
  if (opacity_init) {  // reference: weights N(0, 0.001), first bias 0, last bias 0.1
    w1 = torch::randn({h, in}) * options_.opacity_init_std;
    w2 = torch::randn({out, h}) * options_.opacity_init_std;
    b1 = torch::zeros({h});
    b2 = torch::full({out}, options_.opacity_init_bias);
  }
  params_.Add(name + ".w1", w1, 0);
  params_.Add(name + ".b1", b1, 0);
  params_.Add(name + ".w2", w2, 0);
  params_.Add(name + ".b2", b2, 0);
}

void AnchorModel::InitFromPoints(const std::vector<Eigen::Vector3d>& points) {
  ATLASGS_CHECK(!points.empty(), "cannot initialise anchors from an empty point cloud");
  torch::manual_seed(options_.seed);
  anchors_ = VoxelizePoints(points, options_.voxel_size);
  const int64_t n = anchors_.size(0);
  const int k = options_.num_offsets;

  // log(sqrt(mean squared distance to the 3 nearest other anchors)), 2DGS/Scaffold's distCUDA2.
  open3d::geometry::PointCloud pc;
  auto acc = anchors_.accessor<float, 2>();
  pc.points_.resize(n);
  for (int64_t i = 0; i < n; ++i) pc.points_[i] = Eigen::Vector3d(acc[i][0], acc[i][1], acc[i][2]);
  open3d::geometry::KDTreeFlann tree(pc);
  std::vector<float> log_scale(n);
#pragma omp parallel for
  for (int64_t i = 0; i < n; ++i) {
    std::vector<int> idx;
    std::vector<double> d2;
    const int found = tree.SearchKNN(pc.points_[i], 4, idx, d2);  // includes the point itself
    double mean = 0;
    int cnt = 0;
    for (int j = 0; j < found; ++j)
      if (idx[j] != i) {
        mean += d2[j];
        ++cnt;
      }
    mean = cnt ? mean / cnt : options_.voxel_size * options_.voxel_size;
    log_scale[i] = static_cast<float>(std::log(std::sqrt(std::max(mean, 1e-7))));
  }
  torch::Tensor scaling = torch::from_blob(log_scale.data(), {n, 1}, torch::kFloat32).repeat({1, 5}).clone();

  params_ = Adam();
  params_.Add("offset", torch::zeros({n, k, 3}), 0);
  params_.Add("anchor_feat", torch::zeros({n, options_.feature_dim}), 0);
  params_.Add("anchor_sem_feat", torch::zeros({n, options_.semantic_dim}), 0);
  params_.Add("scaling", scaling, 0);
  AddMlp("mlp_opacity", options_.feature_dim, k, /*opacity_init=*/true);
  AddMlp("mlp_cov", options_.feature_dim, 6 * k, false);
  AddMlp("mlp_color", options_.feature_dim + 3, 3 * k, false);
  AddMlp("mlp_sem", options_.semantic_dim, kNumSemanticClasses * k, false);
}

void AnchorModel::SetLearningRates(const AnchorLearningRates& lr) {
  params_.SetLr("offset", lr.offset);
  params_.SetLr("anchor_feat", lr.anchor_feat);
  params_.SetLr("anchor_sem_feat", lr.anchor_sem_feat);
  params_.SetLr("scaling", lr.scaling);
  const double mlp[4] = {lr.mlp_opacity, lr.mlp_cov, lr.mlp_color, lr.mlp_sem};
  for (int m = 0; m < 4; ++m)
    for (const char* p : {".w1", ".b1", ".w2", ".b2"}) params_.SetLr(std::string(kMlpNames[m]) + p, mlp[m]);
}

torch::Tensor AnchorModel::Mlp(const std::string& name, const torch::Tensor& x) const {
  const torch::Tensor &w1 = params_.Param(name + ".w1"), &b1 = params_.Param(name + ".b1");
  const torch::Tensor &w2 = params_.Param(name + ".w2"), &b2 = params_.Param(name + ".b2");
  if (options_.fused_decode) return TwoLayerMlp(x, w1, b1, w2, b2);
  return torch::linear(torch::relu(torch::linear(x, w1, b1)), w2, b2);
}

torch::Tensor AnchorModel::VisibleAnchors(const Camera& camera, double near_plane) const {
  torch::NoGradGuard no_grad;
  // Each anchor's reach: its farthest offset (scaled) plus 3 sigma of its largest surfel scale;
  // one pass over the anchors (this runs for every training view).
  const torch::Tensor scaling = params_.Param("scaling").contiguous();
  const torch::Tensor offset = params_.Param("offset").contiguous();
  const int64_t n = scaling.size(0), k = offset.size(1), width = scaling.size(1);
  torch::Tensor reach = torch::empty({n}, torch::kFloat32);
  const float* s = scaling.data_ptr<float>();
  const float* o = offset.data_ptr<float>();
  float* out = reach.data_ptr<float>();
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    const float* si = s + width * i;  // log scales: 3 for the offsets, 2 for the surfels
    const float e[3] = {std::exp(si[0]), std::exp(si[1]), std::exp(si[2])};
    float farthest = 0;
    for (int64_t j = 0; j < k; ++j) {
      const float* oj = o + 3 * (i * k + j);
      const float x = oj[0] * e[0], y = oj[1] * e[1], z = oj[2] * e[2];
      farthest = std::max(farthest, std::sqrt(x * x + y * y + z * z));
    }
    out[i] = farthest + 3.0f * std::max(std::exp(si[3]), std::exp(si[4]));
  }
  return SpheresInFrustum(anchors_, reach, camera, near_plane);
}

DecodedSurfels AnchorModel::Decode(const torch::Tensor& ids, const Eigen::Vector3d& center) const {
  const int64_t v = ids.size(0);
  const int k = options_.num_offsets;
  DecodedSurfels out;
  out.visible_anchors = ids;
  const torch::Tensor a = anchors_.index_select(0, ids);
  const torch::Tensor feat = GatherRows(params_.Param("anchor_feat"), ids);
  const torch::Tensor sem_feat = GatherRows(params_.Param("anchor_sem_feat"), ids);
  const torch::Tensor scaling = GatherRows(params_.Param("scaling"), ids);
  const torch::Tensor offset = GatherRows(params_.Param("offset"), ids);

  const torch::Tensor c = torch::tensor({static_cast<float>(center.x()), static_cast<float>(center.y()),
                                         static_cast<float>(center.z())});
  torch::Tensor dir = a - c;
  dir = dir / (dir.norm(2, 1, true) + 1e-5);

  if (options_.fused_decode) {
    DecodedSurfels fused =
        FusedDecode({ids, a, scaling, offset, Mlp("mlp_opacity", feat), Mlp("mlp_cov", feat),
                     Mlp("mlp_color", torch::cat({feat, dir}, 1)), Mlp("mlp_sem", sem_feat)},
                    options_.min_scale);
    fused.visible_anchors = ids;
    return fused;
  }
  const torch::Tensor opacity = torch::tanh(Mlp("mlp_opacity", feat)).reshape({v * k});
  const torch::Tensor cov = Mlp("mlp_cov", feat).reshape({v * k, 6});
  const torch::Tensor color = torch::sigmoid(Mlp("mlp_color", torch::cat({feat, dir}, 1))).reshape({v * k, 3});
  const torch::Tensor sem =
      torch::softmax(Mlp("mlp_sem", sem_feat).reshape({v * k, kNumSemanticClasses}), -1);
  const torch::Tensor means =
      (a.unsqueeze(1) + offset * torch::exp(scaling.slice(1, 0, 3)).unsqueeze(1)).reshape({v * k, 3});
  const torch::Tensor base_scale = torch::exp(scaling.slice(1, 3, 5)).unsqueeze(1).expand({v, k, 2}).reshape({v * k, 2});
  const torch::Tensor scales = base_scale * torch::sigmoid(cov.slice(1, 0, 2)) + options_.min_scale;
  const torch::Tensor quats = torch::nn::functional::normalize(
      cov.slice(1, 2, 6), torch::nn::functional::NormalizeFuncOptions().dim(1));

  // Selection: a surfel exists only where its opacity is > 0 (NaN compares false).
  const torch::Tensor keep = (opacity > 0).nonzero().squeeze(1);
  out.means = means.index_select(0, keep);
  out.scales = scales.index_select(0, keep);
  out.quats = quats.index_select(0, keep);
  out.opacities = opacity.index_select(0, keep);
  out.colors = color.index_select(0, keep);
  out.semantics = sem.index_select(0, keep);
  // keep indexes the flattened [V*K] visible slots: anchor = keep / K, offset = keep % K.
  out.anchor_ids = ids.index_select(0, torch::div(keep, k, "floor"));
  out.slot_ids = out.anchor_ids * k + torch::remainder(keep, k);
  return out;
}

DecodedSurfels AnchorModel::DecodeForView(const Camera& camera) const {
  return Decode(VisibleAnchors(camera), camera.Center());
}

DecodedSurfels AnchorModel::DecodeAll(const Eigen::Vector3d& viewpoint) const {
  return Decode(torch::arange(NumAnchors(), torch::kInt64), viewpoint);
}

torch::Tensor AnchorModel::RawOpacities() const {
  torch::NoGradGuard no_grad;
  return torch::tanh(Mlp("mlp_opacity", params_.Param("anchor_feat")));
}

void AnchorModel::KeepAnchors(const torch::Tensor& keep_mask) {
  for (const char* p : kAnchorParams) params_.KeepRows(p, keep_mask);
  anchors_ = anchors_.index_select(0, keep_mask.nonzero().squeeze(1));
}

void AnchorModel::AddAnchors(const torch::Tensor& positions, const torch::Tensor& log_scales,
                             const torch::Tensor& features, const torch::Tensor& semantic_features) {
  const int64_t m = positions.size(0);
  if (m == 0) return;
  params_.AppendRows("offset", torch::zeros({m, options_.num_offsets, 3}));
  params_.AppendRows("anchor_feat", features);
  params_.AppendRows("anchor_sem_feat", semantic_features);
  params_.AppendRows("scaling", log_scales);
  anchors_ = torch::cat({anchors_, positions.to(torch::kFloat32)}, 0);
}

void AnchorModel::Save(torch::serialize::OutputArchive& archive) const {
  archive.write("model/anchors", anchors_);
  params_.Save(archive);
}

void AnchorModel::Load(torch::serialize::InputArchive& archive) {
  anchors_ = ReadTensor(archive, "model/anchors");
  // Parameter shapes follow the checkpoint: re-register with the right sizes, then load values.
  const int64_t n = anchors_.size(0);
  const int k = options_.num_offsets;
  params_ = Adam();
  params_.Add("offset", torch::zeros({n, k, 3}), 0);
  params_.Add("anchor_feat", torch::zeros({n, options_.feature_dim}), 0);
  params_.Add("anchor_sem_feat", torch::zeros({n, options_.semantic_dim}), 0);
  params_.Add("scaling", torch::zeros({n, 5}), 0);
  AddMlp("mlp_opacity", options_.feature_dim, k, true);
  AddMlp("mlp_cov", options_.feature_dim, 6 * k, false);
  AddMlp("mlp_color", options_.feature_dim + 3, 3 * k, false);
  AddMlp("mlp_sem", options_.semantic_dim, kNumSemanticClasses * k, false);
  params_.Load(archive);
}

}  // namespace atlasgs
