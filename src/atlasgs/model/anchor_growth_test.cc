#include "atlasgs/model/anchor_growth.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace atlasgs {
namespace {

// Two anchors 1 m apart; offsets placed by hand.
AnchorModel TwoAnchors() {
  AnchorModel model;
  model.InitFromPoints({{0, 0, 0}, {1, 0, 0}});
  torch::NoGradGuard g;
  model.params().Param("scaling").fill_(0.0);  // offsets scale 1, base scale exp(0) = 1
  return model;
}

// The first seed whose level-0 draws (one per slot, in slot order) keep every slot in `kept`: a
// slot is a candidate where its draw is above 0.5, the documented draw rule.
uint64_t SeedKeeping(int slots, const std::vector<int>& kept) {
  for (uint64_t seed = 0;; ++seed) {
    std::mt19937_64 probe(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<double> draws(slots);
    for (auto& d : draws) d = u(probe);
    if (std::all_of(kept.begin(), kept.end(), [&](int slot) { return draws[slot] > 0.5; })) return seed;
  }
}

TEST(AnchorGrowth, GrowsAtLevelZeroInFreeCellsOnly) {
  AnchorModel model = TwoAnchors();
  {
    torch::NoGradGuard g;
    auto off = model.params().Param("offset");
    off[0][0] = torch::tensor({0.5, 0.0, 0.0});   // -> cell round(0.5/0.16)=3 -> 0.48: free
    off[0][1] = torch::tensor({1.0, 0.02, 0.0});  // -> cell of anchor 1 (6.25 -> 6): occupied at 0.16
    off[0][2] = torch::tensor({0.0, 0.5, 0.0});   // high grad but too few visits
    model.params().Param("anchor_feat")[0].fill_(2.0);
  }
  AnchorGrowthStats stats;
  stats.Reset(2, 10);
  stats.offset_grad_accum.index_put_({0}, 30 * 1e-3);
  stats.offset_visits.index_put_({0}, 30);
  stats.offset_grad_accum.index_put_({1}, 30 * 1e-3);
  stats.offset_visits.index_put_({1}, 30);
  stats.offset_grad_accum.index_put_({2}, 10 * 1e-3);
  stats.offset_visits.index_put_({2}, 10);
  AnchorGrowthOptions opt;
  opt.update_depth = 1;
  std::mt19937_64 rng(SeedKeeping(2, {0, 1}));
  GrowthReport r = GrowAndPruneAnchors(model, stats, opt, rng);
  ASSERT_EQ(r.added, 1);
  EXPECT_EQ(model.NumAnchors(), 3);
  const torch::Tensor a = model.anchors()[2];
  EXPECT_NEAR(a[0].item<float>(), 0.48f, 1e-6);
  EXPECT_NEAR(a[1].item<float>(), 0.f, 1e-6);
  EXPECT_NEAR(model.params().Param("scaling")[2][0].item<float>(), std::log(0.16f), 1e-6);
  EXPECT_FLOAT_EQ(model.params().Param("anchor_feat")[2][5].item<float>(), 2.f);  // inherited (max)
  EXPECT_EQ(model.params().Param("offset")[2].abs().sum().item<float>(), 0.f);
  // Statistics: eligible slots reset, the ineligible one kept, rows added for the new anchor.
  EXPECT_EQ(stats.offset_visits.size(0), 30);
  EXPECT_EQ(stats.offset_visits[0].item<double>(), 0.0);
  EXPECT_EQ(stats.offset_visits[2].item<double>(), 10.0);
}

// Anchor 0's ten offsets in ten free level-0 cells, slot j with mean gradient (j + 1) e-3.
AnchorModel TenCandidates(AnchorGrowthStats* stats) {
  AnchorModel model = TwoAnchors();
  {
    torch::NoGradGuard g;
    auto off = model.params().Param("offset");
    for (int j = 0; j < 10; ++j) off[0][j] = torch::tensor({0.0, 0.5 + 0.3 * j, 0.0});
  }
  stats->Reset(2, 10);
  for (int j = 0; j < 10; ++j) {
    stats->offset_grad_accum.index_put_({j}, 30 * (j + 1) * 1e-3);
    stats->offset_visits.index_put_({j}, 30);
  }
  return model;
}

// The y coordinates of the anchors after the first two.
std::vector<float> NewAnchorsY(const AnchorModel& model) {
  std::vector<float> y;
  for (int64_t i = 2; i < model.NumAnchors(); ++i) y.push_back(model.anchors()[i][1].item<float>());
  return y;
}

// Each surfel with a positive radius adds the norm of its screen-space gradient's first two
// components, and one visit, to its own slot; every anchor counts the view.
TEST(AnchorGrowth, AccumulateAddsEachVisibleSurfelsGradientNormToItsSlot) {
  AnchorGrowthStats stats;
  stats.Reset(3, 4);
  DecodedSurfels s;
  s.means = torch::zeros({4, 3});
  s.slot_ids = torch::tensor({5, 0, 11, 7}, torch::kInt64);
  const torch::Tensor radii = torch::tensor({2, 0, 1, 3}, torch::kInt32);
  const torch::Tensor g2d = torch::tensor({3.f, 4.f, 9.f, 1.f, 1.f, 1.f, 0.f, -2.f, 5.f, 6.f, 8.f, 0.f}).view({4, 3});
  stats.Accumulate(s, radii, g2d);
  stats.Accumulate(s, radii, g2d);
  std::vector<double> accum(12, 0.0), visits(12, 0.0);
  accum[5] = 10, accum[11] = 4, accum[7] = 20;  // 2 x (5, 2, 10); slot 0's surfel has radius 0
  visits[5] = visits[11] = visits[7] = 2;
  EXPECT_TRUE(stats.offset_grad_accum.equal(torch::tensor(accum, torch::kFloat64)));
  EXPECT_TRUE(stats.offset_visits.equal(torch::tensor(visits, torch::kFloat64)));
  EXPECT_TRUE(stats.anchor_visits.equal(torch::full({3}, 2.0, torch::kFloat64)));
}

// A candidate slot inherits the features of the anchor it belongs to (slot s of anchor s / k),
// the element-wise maximum where two candidates share a cell.
TEST(AnchorGrowth, NewAnchorsInheritTheirParentsFeatures) {
  AnchorModel model = TwoAnchors();
  const int k = model.options().num_offsets;
  {
    torch::NoGradGuard g;
    auto off = model.params().Param("offset");
    off[1][3] = torch::tensor({0.0, 0.5, 0.0});   // anchor 1's slot 3 -> (1, 0.48): a free cell
    off[0][7] = torch::tensor({1.0, 0.52, 0.0});  // anchor 0's slot 7 -> the same cell
    off[1][4] = torch::tensor({0.0, -0.5, 0.0});  // anchor 1's slot 4 -> (1, -0.48) alone
    auto feat = model.params().Param("anchor_feat");
    feat[0].fill_(-1.0);
    feat[0][0] = 5.0;  // anchor 0 wins this channel in the shared cell
    feat[1].fill_(3.0);
    model.params().Param("anchor_sem_feat")[1].fill_(4.0);
  }
  AnchorGrowthStats stats;
  stats.Reset(2, k);
  for (const int64_t slot : {int64_t(k + 3), int64_t(7), int64_t(k + 4)}) {
    stats.offset_grad_accum.index_put_({slot}, 30 * 1e-3);
    stats.offset_visits.index_put_({slot}, 30);
  }
  AnchorGrowthOptions opt;
  opt.update_depth = 1;
  std::mt19937_64 rng(SeedKeeping(2 * k, {k + 3, 7, k + 4}));
  const GrowthReport r = GrowAndPruneAnchors(model, stats, opt, rng);
  ASSERT_EQ(r.added, 2);
  // New anchors in cell order: (1, -0.48) first, then (1, 0.48).
  const torch::Tensor feat = model.params().Param("anchor_feat");
  const torch::Tensor sem = model.params().Param("anchor_sem_feat");
  EXPECT_NEAR(model.anchors()[2][1].item<float>(), -0.48f, 1e-6);
  EXPECT_EQ(feat[2].min().item<float>(), 3.f);  // anchor 1's alone
  EXPECT_EQ(feat[2].max().item<float>(), 3.f);
  EXPECT_EQ(sem[2].min().item<float>(), 4.f);
  EXPECT_NEAR(model.anchors()[3][1].item<float>(), 0.48f, 1e-6);
  EXPECT_EQ(feat[3][0].item<float>(), 5.f);  // max(5, 3) from anchor 0
  EXPECT_EQ(feat[3][1].item<float>(), 3.f);  // max(-1, 3) from anchor 1
  EXPECT_EQ(sem[3].min().item<float>(), 4.f);
}

TEST(AnchorGrowth, BudgetKeepsTheCellsWithTheLargestGradient) {
  AnchorGrowthOptions opt;
  opt.update_depth = 1;
  AnchorGrowthStats free_stats, budget_stats;
  AnchorModel unlimited = TenCandidates(&free_stats);
  AnchorModel budgeted = TenCandidates(&budget_stats);
  std::mt19937_64 rng_a(7), rng_b(7);  // the same random draws for both
  const GrowthReport all = GrowAndPruneAnchors(unlimited, free_stats, opt, rng_a);
  ASSERT_GE(all.added, 3) << "seed 7 draws fewer than 3 of the 10 candidates";
  opt.max_anchors = 4;  // the two anchors + 2
  const GrowthReport capped = GrowAndPruneAnchors(budgeted, budget_stats, opt, rng_b);
  EXPECT_EQ(capped.added, 2);
  EXPECT_EQ(capped.over_budget, all.added - 2);
  EXPECT_EQ(budgeted.NumAnchors(), 4);
  // Larger y = larger gradient: the budget keeps the two largest of the unlimited run's new cells.
  std::vector<float> expected = NewAnchorsY(unlimited);
  std::sort(expected.begin(), expected.end());
  expected.erase(expected.begin(), expected.end() - 2);
  std::vector<float> got = NewAnchorsY(budgeted);
  std::sort(got.begin(), got.end());
  EXPECT_EQ(got, expected);
  // Statistics stay aligned with the anchors.
  EXPECT_EQ(budget_stats.anchor_visits.size(0), 4);
  EXPECT_EQ(budget_stats.offset_visits.size(0), 40);
  // At the budget nothing more is added.
  for (int j = 0; j < 10; ++j) {
    budget_stats.offset_grad_accum.index_put_({j}, 30 * 1e-2);
    budget_stats.offset_visits.index_put_({j}, 30);
  }
  EXPECT_EQ(GrowAndPruneAnchors(budgeted, budget_stats, opt, rng_b).added, 0);
  EXPECT_EQ(budgeted.NumAnchors(), 4);
}

TEST(AnchorGrowth, CoarseLevelEmptySkipsFinerLevels) {
  AnchorModel model = TwoAnchors();
  {
    torch::NoGradGuard g;
    model.params().Param("offset")[0][0] = torch::tensor({0.02, 0.0, 0.0});  // same 0.16 cell as anchor 0
  }
  AnchorGrowthStats stats;
  stats.Reset(2, 10);
  stats.offset_grad_accum.index_put_({0}, 1.0);  // way above every level's threshold
  stats.offset_visits.index_put_({0}, 100);
  AnchorGrowthOptions opt;
  for (bool skip : {true, false}) {
    AnchorModel m = TwoAnchors();
    {
      torch::NoGradGuard g;
      m.params().Param("offset")[0][0] = torch::tensor({0.02, 0.0, 0.0});
    }
    AnchorGrowthStats s = stats;
    s.offset_grad_accum = stats.offset_grad_accum.clone();
    s.offset_visits = stats.offset_visits.clone();
    s.anchor_visits = stats.anchor_visits.clone();
    opt.skip_finer_levels_if_coarse_empty = skip;
    // Accept every draw: search a seed with three draws above 0.5/0.25/0.125.
    uint64_t seed = 0;
    for (;; ++seed) {
      std::mt19937_64 probe(seed);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      if (u(probe) > 0.5) {
        for (int i = 1; i < 20; ++i) u(probe);
        if (u(probe) > 0.25) {
          for (int i = 1; i < 20; ++i) u(probe);
          if (u(probe) > 0.125) break;
        }
      }
    }
    std::mt19937_64 rng(seed);
    GrowthReport r = GrowAndPruneAnchors(m, s, opt, rng);
    EXPECT_EQ(r.added_per_level[0], 0);
    // At 0.04 the candidate (0.02 -> cell 0.5 rounds to 0 or 1) may be free; at 0.01 cell 2 is free.
    if (skip) EXPECT_EQ(r.added, 0);
    else EXPECT_GT(r.added, 0);
  }
}

TEST(AnchorGrowth, PrunesWeakAnchorsSeenOftenEnough) {
  AnchorModel model = TwoAnchors();
  {
    torch::NoGradGuard g;
    model.params().Param("mlp_opacity.w2").zero_();
    model.params().Param("mlp_opacity.b2").zero_();  // every raw opacity tanh(0) = 0 < 0.005
    model.params().Param("scaling").fill_(1.0);      // base log-scale above the 0.05 clamp
  }
  AnchorGrowthStats stats;
  stats.Reset(2, 10);
  stats.anchor_visits = torch::tensor({100.0, 10.0}, torch::kFloat64);
  std::mt19937_64 rng(0);
  GrowthReport r = GrowAndPruneAnchors(model, stats, AnchorGrowthOptions{}, rng);
  EXPECT_EQ(r.pruned, 1);
  ASSERT_EQ(model.NumAnchors(), 1);
  EXPECT_FLOAT_EQ(model.anchors()[0][0].item<float>(), 1.f);  // anchor 0 (seen 100 times) went
  EXPECT_EQ(stats.anchor_visits.size(0), 1);
  EXPECT_EQ(stats.anchor_visits[0].item<double>(), 10.0);  // not reset: was <= 50
  EXPECT_FLOAT_EQ(model.params().Param("scaling")[0][3].item<float>(), 0.05f);
  EXPECT_FLOAT_EQ(model.params().Param("scaling")[0][0].item<float>(), 1.f);  // offset scales untouched
}

// The fast draw against the distribution it replaces: the same decisions at every level's threshold
// and the engine left in the same state; a threshold that is not a power of two is refused.
TEST(AnchorGrowth, LuckyDrawsMatchTheUniformDistribution) {
  for (const double keep_below : {0.5, 0.25, 0.125, std::ldexp(1.0, -8)}) {
    std::mt19937_64 fast(42), reference(42);
    const std::vector<uint8_t> draws = LuckyDraws(fast, 200000, keep_below);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    int64_t mismatches = 0, lucky = 0;
    for (const uint8_t d : draws) {
      const bool expected = uniform(reference) > keep_below;
      mismatches += (d != 0) != expected;
      lucky += expected;
    }
    EXPECT_EQ(mismatches, 0) << keep_below;
    EXPECT_NEAR(double(lucky) / draws.size(), 1 - keep_below, 0.01) << keep_below;
    EXPECT_EQ(fast(), reference()) << keep_below;
  }
  std::mt19937_64 rng(1);
  EXPECT_THROW(LuckyDraws(rng, 10, 0.3), std::exception);
  EXPECT_THROW(LuckyDraws(rng, 10, 1.0), std::exception);
}

// Cells are keyed with 21 bits per axis: a scene wider than 2^21 cells is refused with a message,
// not grown into wrongly merged cells.
TEST(AnchorGrowth, RefusesAGridWiderThanItsCellKeys) {
  AnchorModel model;
  model.InitFromPoints({{0, 0, 0}, {4.0e5, 0, 0}});  // 2.5 M cells of 0.16 m
  {
    torch::NoGradGuard g;
    model.params().Param("scaling").fill_(0.0);
  }
  AnchorGrowthStats stats;
  stats.Reset(2, 10);
  stats.offset_grad_accum.fill_(30 * 1e-3);
  stats.offset_visits.fill_(30);
  AnchorGrowthOptions opt;
  opt.update_depth = 1;
  std::mt19937_64 rng(SeedKeeping(20, {0, 10}));
  try {
    GrowAndPruneAnchors(model, stats, opt, rng);
    ADD_FAILURE() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("2^21"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace atlasgs
