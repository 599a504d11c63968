#include "atlasgs/model/surfel_model.h"

#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/PointCloud.h>

#include "atlasgs/util/error.h"
#include "atlasgs/util/serialize.h"

namespace atlasgs {
namespace {
constexpr double kC0 = 0.28209479177387814;  // Y_00
constexpr double kC1 = 0.4886025119029199;
const double kC2[5] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005, -1.0925484305920792,
                       0.5462742152960396};
const double kC3[7] = {-0.5900435899266435, 2.890611442640554, -0.4570457994644658, 0.3731763325901154,
                       -0.4570457994644658, 1.445305721320277, -0.5900435899266435};

torch::Tensor InverseSigmoid(const torch::Tensor& x) { return torch::log(x / (1 - x)); }
}  // namespace

void SurfelModelOptions::Validate() const {
  ATLASGS_CHECK(max_sh_degree >= 0 && max_sh_degree <= 3, "2dgs.max_sh_degree must be in [0, 3]");
  ATLASGS_CHECK(initial_opacity > 0 && initial_opacity < 1, "2dgs.initial_opacity must be in (0, 1)");
  ATLASGS_CHECK(grad_threshold > 0 && percent_dense > 0, "2dgs densification thresholds must be > 0");
}

torch::Tensor EvaluateSh(int degree, const torch::Tensor& sh, const torch::Tensor& d) {
  torch::Tensor r = kC0 * sh.select(1, 0);
  if (degree > 0) {
    const torch::Tensor x = d.select(1, 0).unsqueeze(1), y = d.select(1, 1).unsqueeze(1), z = d.select(1, 2).unsqueeze(1);
    r = r - kC1 * y * sh.select(1, 1) + kC1 * z * sh.select(1, 2) - kC1 * x * sh.select(1, 3);
    if (degree > 1) {
      const torch::Tensor xx = x * x, yy = y * y, zz = z * z, xy = x * y, yz = y * z, xz = x * z;
      r = r + kC2[0] * xy * sh.select(1, 4) + kC2[1] * yz * sh.select(1, 5) +
          kC2[2] * (2 * zz - xx - yy) * sh.select(1, 6) + kC2[3] * xz * sh.select(1, 7) +
          kC2[4] * (xx - yy) * sh.select(1, 8);
      if (degree > 2) {
        r = r + kC3[0] * y * (3 * xx - yy) * sh.select(1, 9) + kC3[1] * xy * z * sh.select(1, 10) +
            kC3[2] * y * (4 * zz - xx - yy) * sh.select(1, 11) +
            kC3[3] * z * (2 * zz - 3 * xx - 3 * yy) * sh.select(1, 12) +
            kC3[4] * x * (4 * zz - xx - yy) * sh.select(1, 13) + kC3[5] * z * (xx - yy) * sh.select(1, 14) +
            kC3[6] * x * (xx - 3 * yy) * sh.select(1, 15);
      }
    }
  }
  return torch::clamp_min(r + 0.5, 0.0);
}

SurfelModel::SurfelModel(SurfelModelOptions options)
    : options_(options), generator_(at::make_generator<at::CPUGeneratorImpl>(options.seed)) {
  options_.Validate();
  RegisterEmpty(0);
}

void SurfelModel::RegisterEmpty(int64_t n) {
  params_ = Adam();
  params_.Add("xyz", torch::zeros({n, 3}), 0);
  params_.Add("features_dc", torch::zeros({n, 1, 3}), 0);
  params_.Add("features_rest", torch::zeros({n, 15, 3}), 0);
  params_.Add("scaling", torch::zeros({n, 2}), 0);
  params_.Add("rotation", torch::zeros({n, 4}), 0);
  params_.Add("opacity", torch::zeros({n, 1}), 0);
  params_.Add("semantic", torch::zeros({n, kNumSemanticClasses}), 0);
}

void SurfelModel::InitFromPoints(const std::vector<Eigen::Vector3d>& xyz, const std::vector<Eigen::Vector3f>& rgb) {
  ATLASGS_CHECK(!xyz.empty() && xyz.size() == rgb.size(), "2dgs: need a non-empty point cloud with colours");
  const int64_t n = static_cast<int64_t>(xyz.size());
  open3d::geometry::PointCloud pc;
  pc.points_ = xyz;
  open3d::geometry::KDTreeFlann tree(pc);
  std::vector<float> pos(n * 3), col(n * 3), log_scale(n);
#pragma omp parallel for
  for (int64_t i = 0; i < n; ++i) {
    std::vector<int> idx;
    std::vector<double> d2;
    const int found = tree.SearchKNN(xyz[i], 4, idx, d2);
    double mean = 0;
    int cnt = 0;
    for (int j = 0; j < found; ++j)
      if (idx[j] != i) mean += d2[j], ++cnt;
    mean = cnt ? mean / cnt : 1e-6;
    log_scale[i] = static_cast<float>(std::log(std::sqrt(std::max(mean, 1e-7))));
    for (int c = 0; c < 3; ++c) {
      pos[i * 3 + c] = static_cast<float>(xyz[i][c]);
      col[i * 3 + c] = static_cast<float>((rgb[i][c] - 0.5) / kC0);  // RGB2SH
    }
  }
  params_ = Adam();
  params_.Add("xyz", torch::from_blob(pos.data(), {n, 3}).clone(), 0);
  params_.Add("features_dc", torch::from_blob(col.data(), {n, 1, 3}).clone(), 0);
  params_.Add("features_rest", torch::zeros({n, 15, 3}), 0);
  params_.Add("scaling", torch::from_blob(log_scale.data(), {n, 1}).repeat({1, 2}).clone(), 0);
  // 2DGS initialises rotations uniformly in [0,1)^4 (normalised on use), not to identity.
  params_.Add("rotation", torch::rand({n, 4}, generator_), 0);
  params_.Add("opacity", InverseSigmoid(torch::full({n, 1}, options_.initial_opacity)), 0);
  params_.Add("semantic", torch::zeros({n, kNumSemanticClasses}), 0);
  active_sh_degree_ = 0;
  ResetStats();
}

void SurfelModel::SetLearningRates(const SurfelLearningRates& lr) {
  params_.SetLr("xyz", lr.position);
  params_.SetLr("features_dc", lr.features_dc);
  params_.SetLr("features_rest", lr.features_rest);
  params_.SetLr("opacity", lr.opacity);
  params_.SetLr("scaling", lr.scaling);
  params_.SetLr("rotation", lr.rotation);
  params_.SetLr("semantic", lr.semantic);
}

DecodedSurfels SurfelModel::Decode(const Eigen::Vector3d& center) const {
  DecodedSurfels d;
  const torch::Tensor xyz = params_.Param("xyz");
  const int64_t n = xyz.size(0);
  const torch::Tensor c = torch::tensor({static_cast<float>(center.x()), static_cast<float>(center.y()),
                                         static_cast<float>(center.z())});
  const torch::Tensor dirs = torch::nn::functional::normalize(
      xyz - c, torch::nn::functional::NormalizeFuncOptions().dim(1));
  const torch::Tensor sh = torch::cat({params_.Param("features_dc"), params_.Param("features_rest")}, 1);
  d.means = xyz;
  d.scales = torch::exp(params_.Param("scaling"));
  d.quats = torch::nn::functional::normalize(params_.Param("rotation"),
                                             torch::nn::functional::NormalizeFuncOptions().dim(1));
  d.opacities = torch::sigmoid(params_.Param("opacity")).squeeze(1);
  d.colors = EvaluateSh(active_sh_degree_, sh, dirs);
  d.semantics = torch::softmax(params_.Param("semantic"), -1);
  d.anchor_ids = torch::arange(n);
  d.slot_ids = d.anchor_ids;
  d.visible_anchors = d.anchor_ids;
  return d;
}

void SurfelModel::ResetStats() {
  const int64_t n = NumSurfels();
  grad_accum_ = torch::zeros({n}, torch::kFloat64);
  grad_denom_ = torch::zeros({n}, torch::kFloat64);
  max_radii_ = torch::zeros({n}, torch::kFloat64);
}

void SurfelModel::AccumulateStats(const torch::Tensor& radii, const torch::Tensor& g2d) {
  torch::NoGradGuard g;
  const torch::Tensor vis = radii > 0;
  max_radii_ = torch::where(vis, torch::maximum(max_radii_, radii.to(torch::kFloat64)), max_radii_);
  if (!g2d.defined()) return;
  const torch::Tensor norms = g2d.slice(1, 0, 2).norm(2, 1).to(torch::kFloat64);
  grad_accum_ += torch::where(vis, norms, torch::zeros_like(norms));
  grad_denom_ += vis.to(torch::kFloat64);
}

void SurfelModel::AppendSurfels(const std::map<std::string, torch::Tensor>& rows) {
  for (const char* p : kParams) params_.AppendRows(p, rows.at(p));
}

void SurfelModel::KeepSurfels(const torch::Tensor& keep) {
  for (const char* p : kParams) params_.KeepRows(p, keep);
  const torch::Tensor idx = keep.nonzero().squeeze(1);
  grad_accum_ = grad_accum_.index_select(0, idx);
  grad_denom_ = grad_denom_.index_select(0, idx);
  max_radii_ = max_radii_.index_select(0, idx);
}

std::array<int64_t, 3> SurfelModel::DensifyAndPrune(double extent, bool prune_big) {
  torch::NoGradGuard no_grad;
  std::array<int64_t, 3> counts{0, 0, 0};
  torch::Tensor grads = grad_accum_ / grad_denom_;
  grads = torch::where(torch::isnan(grads), torch::zeros_like(grads), grads);
  const int64_t n0 = NumSurfels();
  auto rows_of = [&](const torch::Tensor& idx) {
    std::map<std::string, torch::Tensor> rows;
    for (const char* p : kParams) rows[p] = params_.Param(p).detach().index_select(0, idx);
    return rows;
  };
  // Clone: high gradient, small.
  const torch::Tensor max_scale = torch::exp(params_.Param("scaling").detach()).amax(1).to(torch::kFloat64);
  const torch::Tensor high = grads >= options_.grad_threshold;
  const torch::Tensor clone_idx = (high & (max_scale <= options_.percent_dense * extent)).nonzero().squeeze(1);
  counts[0] = clone_idx.size(0);
  if (counts[0] > 0) AppendSurfels(rows_of(clone_idx));
  // Split: high gradient, large; clones are not split (their gradient is padded with 0).
  const int64_t n1 = NumSurfels();
  torch::Tensor split_mask = torch::zeros({n1}, torch::kBool);
  split_mask.slice(0, 0, n0).copy_(high & (max_scale > options_.percent_dense * extent));
  const torch::Tensor split_idx = split_mask.nonzero().squeeze(1);
  counts[1] = split_idx.size(0);
  if (counts[1] > 0) {
    auto rows = rows_of(split_idx);
    const torch::Tensor s = torch::exp(rows["scaling"]);                      // [S,2]
    const torch::Tensor q = torch::nn::functional::normalize(rows["rotation"], torch::nn::functional::NormalizeFuncOptions().dim(1));
    const torch::Tensor w = q.select(1, 0), x = q.select(1, 1), y = q.select(1, 2), z = q.select(1, 3);
    // First two columns of R(q): the surfel's tangent axes.
    const torch::Tensor tu = torch::stack({1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)}, 1);
    const torch::Tensor tv = torch::stack({2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)}, 1);
    std::map<std::string, torch::Tensor> children;
    for (int child = 0; child < 2; ++child) {
      const torch::Tensor sample = torch::randn({s.size(0), 2}, generator_) * s;  // N(0, diag(s_u, s_v)) locally
      auto r = rows;
      r["xyz"] = rows["xyz"] + sample.select(1, 0).unsqueeze(1) * tu + sample.select(1, 1).unsqueeze(1) * tv;
      r["scaling"] = torch::log(s / (0.8 * 2));
      for (const auto& [k, v] : r) children[k] = children.count(k) ? torch::cat({children[k], v}, 0) : v;
    }
    AppendSurfels(children);
    split_mask = torch::cat({split_mask, torch::zeros({2 * counts[1]}, torch::kBool)});
  }
  // Statistics for the new rows, then prune (split parents, transparent, optionally huge).
  const int64_t n2 = NumSurfels();
  auto pad = [&](torch::Tensor& t) { t = torch::cat({t, torch::zeros({n2 - t.size(0)}, torch::kFloat64)}); };
  pad(grad_accum_);
  pad(grad_denom_);
  pad(max_radii_);
  torch::Tensor prune = split_mask | (torch::sigmoid(params_.Param("opacity").detach()).squeeze(1) < options_.min_opacity);
  if (prune_big) {
    const torch::Tensor big_scale = torch::exp(params_.Param("scaling").detach()).amax(1) > options_.max_world_scale * extent;
    prune = prune | (max_radii_ > options_.max_screen_radius) | big_scale;
  }
  counts[2] = prune.sum().item<int64_t>() - counts[1];
  KeepSurfels(~prune);
  ResetStats();
  return counts;
}

void SurfelModel::ResetOpacity() {
  torch::NoGradGuard g;
  auto& o = params_.Param("opacity");
  o.copy_(InverseSigmoid(torch::clamp_max(torch::sigmoid(o), options_.opacity_reset_value)));
  params_.ResetState("opacity");
}

void SurfelModel::Save(torch::serialize::OutputArchive& archive) const {
  params_.Save(archive);
  archive.write("surfels/grad_accum", grad_accum_);
  archive.write("surfels/grad_denom", grad_denom_);
  archive.write("surfels/max_radii", max_radii_);
  archive.write("surfels/sh_degree", torch::tensor(static_cast<int64_t>(active_sh_degree_)));
  archive.write("surfels/generator", generator_.get_state());
}

void SurfelModel::Load(torch::serialize::InputArchive& archive) {
  grad_accum_ = ReadTensor(archive, "surfels/grad_accum");
  grad_denom_ = ReadTensor(archive, "surfels/grad_denom");
  max_radii_ = ReadTensor(archive, "surfels/max_radii");
  active_sh_degree_ = static_cast<int>(ReadTensor(archive, "surfels/sh_degree").item<int64_t>());
  generator_.set_state(ReadTensor(archive, "surfels/generator"));
  RegisterEmpty(grad_accum_.size(0));
  params_.Load(archive);
}

}  // namespace atlasgs
