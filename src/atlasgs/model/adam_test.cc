#include "atlasgs/model/adam.h"

#include <gtest/gtest.h>

#include <functional>
#include <limits>

namespace atlasgs {
namespace {

// Max |ours - torch.optim.Adam| after `iterations` steps on the same loss from `init`, with the
// learning rate lr_at(step) (0 updates only the moments); `moved` gets max |ours - init|.
double DifferenceFromTorchAdam(const torch::Tensor& init, int iterations, const std::function<double(int)>& lr_at,
                               double* moved = nullptr) {
  const torch::Tensor target = torch::randn_like(init);
  Adam ours;
  ours.Add("x", init.clone(), lr_at(0));
  torch::Tensor theirs = init.clone().requires_grad_(true);
  torch::optim::Adam ref({theirs}, torch::optim::AdamOptions(lr_at(0)).eps(1e-15));
  auto loss_fn = [&](const torch::Tensor& x) { return ((x - target).pow(2) * (1 + x.abs())).sum(); };
  for (int it = 0; it < iterations; ++it) {
    ours.SetLr("x", lr_at(it));
    static_cast<torch::optim::AdamOptions&>(ref.param_groups()[0].options()).lr(lr_at(it));
    ours.ZeroGrad();
    loss_fn(ours.Param("x")).backward();
    ours.Step();
    ref.zero_grad();
    loss_fn(theirs).backward();
    ref.step();
  }
  if (moved) *moved = (ours.Param("x") - init).abs().max().item<double>();
  return (ours.Param("x") - theirs).abs().max().item<double>();
}

TEST(Adam, MatchesTorchAdamStepForStep) {
  torch::manual_seed(3);
  EXPECT_LT(DifferenceFromTorchAdam(torch::randn({5, 3}, torch::kFloat64), 20, [](int) { return 0.05; }), 1e-12);
}

// float32, several of the update's chunks, a parameter whose lr is 0 for a while (moments only).
TEST(Adam, MatchesTorchAdamInFloatAcrossChunks) {
  torch::manual_seed(4);
  double moved = 0;
  EXPECT_LT(DifferenceFromTorchAdam(torch::randn({40000, 3}), 12, [](int it) { return it < 3 ? 0.0 : 0.01; }, &moved),
            1e-5);
  EXPECT_GT(moved, 0.05);
}

TEST(Adam, RowSurgeryKeepsMomentsAligned) {
  Adam a;
  a.Add("p", torch::arange(8, torch::kFloat64).reshape({4, 2}), 0.1);
  (a.Param("p") * torch::arange(8, torch::kFloat64).reshape({4, 2})).sum().backward();
  a.Step();
  const torch::Tensor before = a.Param("p").detach().clone();
  a.KeepRows("p", torch::tensor({true, false, true, true}));
  a.AppendRows("p", torch::full({1, 2}, 7.0, torch::kFloat64));
  ASSERT_EQ(a.Param("p").size(0), 4);
  EXPECT_TRUE(a.Param("p")[1].equal(before[2]));
  EXPECT_TRUE(a.Param("p").requires_grad());
  // A second identical gradient moves kept rows by their own moments and the new row by a fresh Adam step.
  a.ZeroGrad();
  a.Param("p").sum().backward();
  a.Step();
  // The new row has zero moments but shares the tensor's step count (2), as in PyTorch when
  // Scaffold-GS appends anchors: step = lr * (0.1 g / (1 - 0.9^2)) / sqrt(0.001 g^2 / (1 - 0.999^2)).
  const double fresh_step = a.Param("p")[3][0].item<double>() - 7.0;
  const double expected = -0.1 * (0.1 / (1 - 0.81)) / std::sqrt(0.001 / (1 - 0.999 * 0.999));
  EXPECT_NEAR(fresh_step, expected, 1e-9);
}

TEST(Adam, SaveLoadRoundTrip) {
  Adam a;
  a.Add("p", torch::randn({3, 2}), 0.01);
  a.Param("p").sum().backward();
  a.Step();
  torch::serialize::OutputArchive out;
  a.Save(out);
  std::ostringstream buf;
  out.save_to(buf);
  Adam b;
  b.Add("p", torch::zeros({3, 2}), 0);
  torch::serialize::InputArchive in;
  std::istringstream ibuf(buf.str());
  in.load_from(ibuf);
  EXPECT_TRUE(Adam::Saved(in, "p"));
  EXPECT_FALSE(Adam::Saved(in, "q"));
  b.Load(in);
  EXPECT_TRUE(b.Param("p").equal(a.Param("p")));
  EXPECT_DOUBLE_EQ(b.Lr("p"), 0.01);
}

// Each non-finite value is found wherever it lies (several parallel chunks of 2^15 elements), in
// float and double; the largest finite values are not flagged.
TEST(Adam, FirstNonFiniteGradientFindsNanAndInfinityAnywhere) {
  const int64_t n = 3 * (int64_t{1} << 15) + 123;
  Adam adam;
  adam.Add("a_float", torch::zeros({n}), 1e-3);
  adam.Add("b_double", torch::zeros({n}, torch::kFloat64), 1e-3);
  adam.Add("c_no_grad", torch::zeros({4}), 1e-3);
  adam.Param("a_float").mutable_grad() = torch::full({n}, std::numeric_limits<float>::max());
  adam.Param("b_double").mutable_grad() = torch::full({n}, -std::numeric_limits<double>::max(), torch::kFloat64);
  EXPECT_EQ(adam.FirstNonFiniteGradient(), "");
  const double bad_values[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity()};
  for (const char* name : {"a_float", "b_double"}) {
    for (const int64_t at : {int64_t(0), int64_t(1) << 15, n - 1}) {
      for (const double bad : bad_values) {
        torch::Tensor g = adam.Param(name).grad();
        const torch::Tensor before = g[at].clone();
        g[at] = bad;
        EXPECT_EQ(adam.FirstNonFiniteGradient(), name) << name << " at " << at << ": " << bad;
        g[at] = before;
      }
    }
  }
  EXPECT_EQ(adam.FirstNonFiniteGradient(), "");
}

}  // namespace
}  // namespace atlasgs
