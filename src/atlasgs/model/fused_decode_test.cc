// The fused decoder against the torch ops it replaces (values and gradients through the whole
// AnchorModel::Decode) and against central finite differences in double.
#include "atlasgs/model/fused_decode.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include "atlasgs/model/anchor_model.h"
#include "atlasgs/util/gradient_check.h"

namespace atlasgs {
namespace {

std::vector<Eigen::Vector3d> CloudPoints() {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 7; ++j) pts.emplace_back(0.1 * i, 0.08 * j, 2.0 + 0.05 * ((i * j) % 3));
  return pts;
}

// A model whose parameters are all random (about half the opacities negative), identical for both
// decoders.
AnchorModel RandomModel(bool fused) {
  AnchorModelOptions o;
  o.fused_decode = fused;
  AnchorModel model(o);
  model.InitFromPoints(CloudPoints());
  torch::NoGradGuard g;
  torch::manual_seed(11);
  for (const std::string& name : model.params().Names()) {
    torch::Tensor& p = model.params().Param(name);
    p.copy_(torch::randn_like(p) * (name == "scaling" ? 0.3 : 0.5) + (name == "scaling" ? -2.0 : 0.0));
  }
  return model;
}

double RelativeError(const torch::Tensor& a, const torch::Tensor& b) {
  const double scale = std::max(b.abs().max().item<double>(), 1e-12);
  return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>() / scale;
}

TEST(FusedDecode, MatchesTheTorchDecoderInValuesAndGradients) {
  AnchorModel fused = RandomModel(true), reference = RandomModel(false);
  const torch::Tensor ids = torch::arange(0, fused.NumAnchors(), 2, torch::kInt64);  // a subset, as a view's
  const Eigen::Vector3d center(0.3, -0.4, 0.2);
  const DecodedSurfels f = fused.Decode(ids, center), r = reference.Decode(ids, center);
  ASSERT_EQ(f.size(), r.size());
  ASSERT_GT(r.size(), 0);
  ASSERT_LT(r.size(), ids.size(0) * 10) << "the random model should drop some slots";
  EXPECT_TRUE(f.anchor_ids.equal(r.anchor_ids));
  EXPECT_TRUE(f.slot_ids.equal(r.slot_ids));
  const std::vector<std::pair<torch::Tensor, torch::Tensor>> outputs = {
      {f.means, r.means}, {f.scales, r.scales}, {f.quats, r.quats}, {f.opacities, r.opacities},
      {f.colors, r.colors}, {f.semantics, r.semantics}};
  for (size_t i = 0; i < outputs.size(); ++i) EXPECT_LT(RelativeError(outputs[i].first, outputs[i].second), 1e-5) << i;

  // One random linear functional of every output, back through the MLPs to every parameter.
  torch::manual_seed(3);
  torch::Tensor lf = torch::zeros({}), lr = torch::zeros({});
  for (const auto& [a, b] : outputs) {
    const torch::Tensor w = torch::randn_like(b);
    lf = lf + (a * w).sum();
    lr = lr + (b * w).sum();
  }
  lf.backward();
  lr.backward();
  for (const std::string& name : reference.params().Names()) {
    const torch::Tensor& gr = reference.params().Param(name).grad();
    const torch::Tensor& gf = fused.params().Param(name).grad();
    ASSERT_TRUE(gr.defined() && gf.defined()) << name;
    EXPECT_GT(gr.abs().max().item<double>(), 0) << name;
    EXPECT_LT(RelativeError(gf, gr), 1e-5) << name;
  }
}

TEST(FusedDecode, GradientsMatchFiniteDifferencesInDouble) {
  const int64_t v = 5, k = 3;
  torch::manual_seed(7);
  const auto d = torch::TensorOptions().dtype(torch::kFloat64);
  // Opacity logits kept away from 0, so that no perturbation changes which slots exist; one slot dropped.
  torch::Tensor opacity_raw = (torch::rand({v, k}, d) * 0.8 + 0.2) * torch::where(torch::rand({v, k}, d) < 0.7, 1.0, -1.0);
  opacity_raw[0][0] = 0.5;
  opacity_raw[1][1] = -0.5;
  std::vector<torch::Tensor> inputs = {torch::randn({v, 5}, d) * 0.3 - 1.0, torch::randn({v, k, 3}, d), opacity_raw,
                                       torch::randn({v, 6 * k}, d),          torch::randn({v, 3 * k}, d),
                                       torch::randn({v, 4 * k}, d)};
  const torch::Tensor anchors = torch::randn({v, 3}, d), ids = torch::arange(v, torch::kInt64) * 3;
  torch::manual_seed(9);
  std::vector<torch::Tensor> weights;
  auto loss = [&](const std::vector<torch::Tensor>& x) {
    const DecodedSurfels o =
        FusedDecode({ids, anchors, x[0], x[1], x[2], x[3], x[4], x[5]}, 1e-4);
    const std::vector<torch::Tensor> outs = {o.means, o.scales, o.quats, o.opacities, o.colors, o.semantics};
    if (weights.empty())
      for (const auto& t : outs) weights.push_back(torch::randn_like(t));
    torch::Tensor l = torch::zeros({}, d);
    for (size_t i = 0; i < outs.size(); ++i) l = l + (outs[i] * weights[i]).sum();
    return l;
  };
  std::vector<torch::Tensor> leaves;
  for (const auto& t : inputs) leaves.push_back(t.clone().requires_grad_(true));
  loss(leaves).backward();
  torch::NoGradGuard g;
  const double eps = 1e-6;
  for (size_t i = 0; i < inputs.size(); ++i) {
    const torch::Tensor flat = inputs[i].reshape({-1});
    const torch::Tensor grad = leaves[i].grad().reshape({-1});
    for (int64_t e = 0; e < flat.numel(); ++e) {
      std::vector<torch::Tensor> plus = inputs, minus = inputs;
      plus[i] = inputs[i].clone();
      minus[i] = inputs[i].clone();
      plus[i].reshape({-1})[e] += eps;
      minus[i].reshape({-1})[e] -= eps;
      const double numeric = (loss(plus).item<double>() - loss(minus).item<double>()) / (2 * eps);
      EXPECT_NEAR(grad[e].item<double>(), numeric, 1e-6 * std::max(1.0, std::abs(numeric))) << "input " << i << " element " << e;
    }
  }
  // The dropped slot (anchor 1, offset 1) has no output and no gradient.
  for (int i = 2; i < 6; ++i) EXPECT_EQ(leaves[i].grad()[1].reshape({k, -1})[1].abs().max().item<double>(), 0) << i;
}

// The backward writes every gradient value itself (its outputs are not zero-filled first): with a
// loss of the centres alone, the raw MLP outputs get exact zeros, the offsets and scalings not.
TEST(FusedDecode, OutputsWithoutALossGetExactZeroGradients) {
  const int64_t v = 40, k = 10;
  torch::manual_seed(5);
  std::vector<torch::Tensor> x = {torch::randn({v, 5}), torch::randn({v, k, 3}), torch::randn({v, k}),
                                  torch::randn({v, 6 * k}), torch::randn({v, 3 * k}), torch::randn({v, 4 * k})};
  for (torch::Tensor& t : x) t.requires_grad_(true);
  const DecodedSurfels o =
      FusedDecode({torch::arange(v, torch::kInt64), torch::randn({v, 3}), x[0], x[1], x[2], x[3], x[4], x[5]}, 1e-4);
  o.means.sum().backward();
  EXPECT_GT(x[0].grad().slice(1, 0, 3).abs().min().item<double>(), 0);
  EXPECT_EQ(x[0].grad().slice(1, 3, 5).abs().max().item<double>(), 0);
  EXPECT_GT(x[1].grad().abs().max().item<double>(), 0);
  for (int i = 2; i < 6; ++i) EXPECT_EQ(x[i].grad().abs().max().item<double>(), 0) << i;
}

TEST(FusedDecode, ANonFiniteOpacityDropsItsSlotAndNothingElse) {
  const int64_t v = 2, k = 2;
  torch::Tensor opacity_raw = torch::tensor({{0.3f, NAN}, {0.2f, -0.1f}});
  const DecodedSurfels o =
      FusedDecode({torch::arange(v, torch::kInt64), torch::zeros({v, 3}), torch::zeros({v, 5}), torch::zeros({v, k, 3}),
                   opacity_raw, torch::randn({v, 6 * k}), torch::zeros({v, 3 * k}), torch::zeros({v, 4 * k})},
                  0.0);
  EXPECT_TRUE(o.slot_ids.equal(torch::tensor({0, 2}, torch::kInt64)));
  EXPECT_TRUE(o.anchor_ids.equal(torch::tensor({0, 1}, torch::kInt64)));
  EXPECT_TRUE(torch::isfinite(o.opacities).all().item<bool>());
}

// With 3000 rows and two threads the rows are split in two chunks: the weight gradients are sums
// of two partial products. Against the torch composition it replaced, in float and double, and
// against finite differences on a few rows in double.
TEST(TwoLayerMlp, MatchesTheTorchCompositionAcrossRowChunks) {
  at::set_num_threads(2);
  torch::manual_seed(8);
  for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
    const auto o = torch::TensorOptions().dtype(dtype);
    std::vector<torch::Tensor> ours = {torch::randn({3000, 35}, o), torch::randn({32, 35}, o) * 0.3,
                                       torch::randn({32}, o) * 0.1, torch::randn({30, 32}, o) * 0.3,
                                       torch::randn({30}, o) * 0.1};
    std::vector<torch::Tensor> theirs;
    for (torch::Tensor& t : ours) {
      theirs.push_back(t.clone().requires_grad_(true));
      t.requires_grad_(true);
    }
    const torch::Tensor y = TwoLayerMlp(ours[0], ours[1], ours[2], ours[3], ours[4]);
    const torch::Tensor r =
        torch::linear(torch::relu(torch::linear(theirs[0], theirs[1], theirs[2])), theirs[3], theirs[4]);
    const double tol = dtype == torch::kFloat32 ? 1e-5 : 1e-12;
    EXPECT_LT(RelativeError(y.detach(), r.detach()), tol);
    const torch::Tensor w = torch::randn_like(r);
    (y * w).sum().backward();
    (r * w).sum().backward();
    for (size_t j = 0; j < ours.size(); ++j) EXPECT_LT(RelativeError(ours[j].grad(), theirs[j].grad()), tol) << j;
  }
  const auto d = torch::TensorOptions().dtype(torch::kFloat64);
  const torch::Tensor x0 = torch::randn({5, 4}, d), w1 = torch::randn({6, 4}, d), b1 = torch::randn({6}, d),
                      w2 = torch::randn({3, 6}, d), b2 = torch::randn({3}, d), weights = torch::randn({5, 3}, d);
  EXPECT_LT(GradientError([&](const torch::Tensor& x) { return (TwoLayerMlp(x, w1, b1, w2, b2) * weights).sum(); }, x0),
            1e-6);
  EXPECT_LT(GradientError([&](const torch::Tensor& w) { return (TwoLayerMlp(x0, w, b1, w2, b2) * weights).sum(); }, w1),
            1e-6);
}

// Against index_select, values and gradients bit for bit: rows gathered once (the parallel
// backward, where rows never gathered get zeros), rows gathered twice (summed), an empty gather and
// a 3-D table; and ids outside the table are an error, not a read out of bounds.
TEST(GatherRows, MatchesIndexSelectValuesAndGradients) {
  torch::manual_seed(4);
  const std::vector<std::vector<int64_t>> cases = {{7, 0, 3, 11}, {2, 5, 2, 9, 5}, {}};
  for (const auto dtype : {torch::kFloat32, torch::kFloat64})
    for (const std::vector<int64_t>& ids_list : cases)
      for (const std::vector<int64_t>& shape : {std::vector<int64_t>{12, 5}, std::vector<int64_t>{12, 3, 2}}) {
        const torch::Tensor ids = torch::tensor(ids_list, torch::kInt64);
        const torch::Tensor ours = torch::randn(shape, torch::TensorOptions().dtype(dtype)).requires_grad_(true);
        const torch::Tensor theirs = ours.detach().clone().requires_grad_(true);
        const torch::Tensor a = GatherRows(ours, ids), b = theirs.index_select(0, ids);
        ASSERT_TRUE(a.equal(b));
        const torch::Tensor w = torch::randn_like(b);
        (a * w).sum().backward();
        (b * w).sum().backward();
        EXPECT_TRUE(ours.grad().equal(theirs.grad())) << ids_list.size() << " ids, dtype " << dtype;
      }
  const torch::Tensor table = torch::randn({4, 2}).requires_grad_(true);
  EXPECT_THROW(GatherRows(table, torch::tensor({1, 4}, torch::kInt64)), std::exception);
  EXPECT_THROW(GatherRows(table, torch::tensor({-1}, torch::kInt64)), std::exception);
}

}  // namespace
}  // namespace atlasgs
