#include "atlasgs/model/anchor_growth.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <ATen/Parallel.h>

#include "atlasgs/util/error.h"

namespace atlasgs {

void AnchorGrowthOptions::Validate() const {
  ATLASGS_CHECK(grad_threshold > 0, "growth.grad_threshold must be > 0");
  ATLASGS_CHECK(update_depth >= 1 && update_depth <= 8, "growth.update_depth must be in [1, 8]");
  ATLASGS_CHECK(hierarchy_factor >= 2 && init_factor >= 1, "growth factors must be >= 2 / >= 1");
  ATLASGS_CHECK(interval > 0, "growth.interval must be > 0");
  ATLASGS_CHECK(pixels_per_anchor > 0, "growth.pixels_per_anchor must be > 0");
}

void AnchorGrowthStats::Reset(int64_t n, int k) {
  num_offsets = k;
  offset_grad_accum = torch::zeros({n * k}, torch::kFloat64);
  offset_visits = torch::zeros({n * k}, torch::kFloat64);
  anchor_visits = torch::zeros({n}, torch::kFloat64);
}

void AnchorGrowthStats::Accumulate(const DecodedSurfels& s, const torch::Tensor& radii, const torch::Tensor& g2d) {
  torch::NoGradGuard no_grad;
  anchor_visits += 1;
  if (s.size() == 0 || !g2d.defined()) return;
  const torch::Tensor r = radii.to(torch::kInt32).contiguous(), g = g2d.to(torch::kFloat32).contiguous();
  const torch::Tensor slots = s.slot_ids.contiguous();
  const int64_t n = s.size(), cols = g.size(1);
  ATLASGS_CHECK(r.numel() == n && g.dim() == 2 && g.size(0) == n && cols >= 2 && slots.scalar_type() == torch::kInt64,
                "growth statistics: radii, means2d gradient and slot ids do not match the ", n, " surfels");
  ATLASGS_CHECK(offset_grad_accum.is_contiguous() && offset_visits.is_contiguous() &&
                    offset_grad_accum.scalar_type() == torch::kFloat64 &&
                    offset_visits.scalar_type() == torch::kFloat64,
                "growth statistics: the accumulators must be contiguous float64");
  const int32_t* rp = r.data_ptr<int32_t>();
  const float* gp = g.data_ptr<float>();
  const int64_t* sp = slots.data_ptr<int64_t>();
  double *accum = offset_grad_accum.data_ptr<double>(), *visits = offset_visits.data_ptr<double>();
  const int64_t num_slots = offset_visits.numel();
  // One pass; a slot holds at most one surfel, so no two iterations add to one statistic. (As torch
  // ops, the gathers, the norm and two index_add_ took 1 ms a step.)
  at::parallel_for(0, n, 1 << 12, [&](int64_t begin, int64_t end) {
    for (int64_t m = begin; m < end; ++m) {
      if (rp[m] <= 0) continue;
      const int64_t slot = sp[m];
      ATLASGS_CHECK(slot >= 0 && slot < num_slots, "growth statistics: slot id ", slot, " out of range");
      const float gx = gp[m * cols], gy = gp[m * cols + 1];
      accum[slot] += double(std::sqrt(gx * gx + gy * gy));
      visits[slot] += 1;
    }
  });
}

namespace {

// Integer grid coordinates of points for a cell size.
torch::Tensor GridOf(const torch::Tensor& points, double cell) { return torch::round(points / cell).to(torch::kInt64); }

// Grid cells ([M, 3] int64) as one int64 key each: 21 bits per axis, counted from `lo`, so that keys
// compare as the cells do lexicographically (x, then y, then z).
class CellKeys {
 public:
  static constexpr int kBits = 21;
  // The cells of every set given must lie in one box of fewer than 2^21 cells per axis.
  explicit CellKeys(const std::vector<const torch::Tensor*>& sets) {
    int64_t lo[3], hi[3];
    std::fill(lo, lo + 3, std::numeric_limits<int64_t>::max());
    std::fill(hi, hi + 3, std::numeric_limits<int64_t>::min());
    for (const torch::Tensor* cells : sets) {
      if (cells->size(0) == 0) continue;
      const torch::Tensor a = std::get<0>(cells->min(0)), b = std::get<0>(cells->max(0));
      for (int c = 0; c < 3; ++c) {
        lo[c] = std::min(lo[c], a[c].item<int64_t>());
        hi[c] = std::max(hi[c], b[c].item<int64_t>());
      }
    }
    for (int c = 0; c < 3; ++c) {
      ATLASGS_CHECK(hi[c] < lo[c] || hi[c] - lo[c] < (int64_t{1} << kBits), "anchor growth: the grid cells span ",
                    hi[c] - lo[c] + 1, " cells on axis ", c, ", more than the 2^21 its cell keys hold; use a larger ",
                    "voxel size");
      lo_[c] = hi[c] < lo[c] ? 0 : lo[c];
    }
  }
  torch::Tensor Encode(const torch::Tensor& cells) const {
    const torch::Tensor o = cells - torch::tensor({lo_[0], lo_[1], lo_[2]}, torch::kInt64);
    return o.select(1, 0) * (int64_t{1} << (2 * kBits)) + o.select(1, 1) * (int64_t{1} << kBits) + o.select(1, 2);
  }
  torch::Tensor Decode(const torch::Tensor& keys) const {
    const int64_t mask = (int64_t{1} << kBits) - 1;
    return torch::stack({torch::bitwise_right_shift(keys, 2 * kBits) + lo_[0],
                         torch::bitwise_and(torch::bitwise_right_shift(keys, kBits), mask) + lo_[1],
                         torch::bitwise_and(keys, mask) + lo_[2]},
                        1);
  }

 private:
  int64_t lo_[3] = {0, 0, 0};
};

// Keys not in `occupied` (sorted).
torch::Tensor NotOccupied(const torch::Tensor& keys, const torch::Tensor& occupied) {
  if (occupied.size(0) == 0 || keys.size(0) == 0) return torch::ones({keys.size(0)}, torch::kBool);
  const torch::Tensor pos = torch::searchsorted(occupied, keys).clamp_max(occupied.size(0) - 1);
  return occupied.index_select(0, pos) != keys;
}

}  // namespace

GrowthReport GrowAndPruneAnchors(AnchorModel& model, AnchorGrowthStats& stats, const AnchorGrowthOptions& opt,
                                 std::mt19937_64& rng) {
  opt.Validate();
  torch::NoGradGuard no_grad;
  GrowthReport report;
  const int k = model.options().num_offsets;
  const int64_t n0 = model.NumAnchors();
  ATLASGS_CHECK(stats.anchor_visits.size(0) == n0, "growth statistics do not match the anchor count");

  torch::Tensor grads = stats.offset_grad_accum / stats.offset_visits;
  grads = torch::where(torch::isnan(grads), torch::zeros_like(grads), grads);
  const torch::Tensor eligible = stats.offset_visits > opt.interval * opt.success_threshold * 0.5;

  // What the candidates' positions and the new anchors' features are made of, for the original anchors.
  auto& p = model.params();
  const torch::Tensor scaling = p.Param("scaling").detach();
  const torch::Tensor offset_scale = torch::exp(scaling.slice(1, 0, 3));
  const torch::Tensor offsets = p.Param("offset").detach().reshape({n0 * k, 3});
  // Position of slots s (anchor s / k): anchor + offset * exp(scaling[0:3]), the same float
  // operations as over all n0 k slots, for the candidates only (all slots' took 3 ms of a 16 ms
  // growth step at 34k anchors).
  const torch::Tensor anchors = model.anchors();  // the n0 original ones (growth appends after them)
  auto positions_of = [&](const torch::Tensor& s, const torch::Tensor& parents) {
    return anchors.index_select(0, parents) + offsets.index_select(0, s) * offset_scale.index_select(0, parents);
  };
  // The parent features are gathered per candidate below (slot s belongs to anchor s / k), not
  // repeated for every slot: that copy was [n0 k, 32] per feature, 55 ms at 34k anchors.
  const torch::Tensor feat = p.Param("anchor_feat").detach();
  const torch::Tensor sem_feat = p.Param("anchor_sem_feat").detach();

  // Seeded uniform draws, reproducible for checkpoint/resume (torch's global RNG is not used here).
  for (int m = 0; m < opt.update_depth; ++m) {
    const double threshold = opt.grad_threshold * std::pow(opt.hierarchy_factor / 2, m);
    const double cell = model.options().voxel_size * (opt.init_factor / static_cast<int>(std::pow(opt.hierarchy_factor, m)));
    std::vector<uint8_t> draw = LuckyDraws(rng, n0 * k, std::pow(0.5, m + 1));  // candidate if rand > 0.5^(m+1)
    const torch::Tensor lucky = torch::from_blob(draw.data(), {n0 * k}, torch::kUInt8).to(torch::kBool);
    const torch::Tensor cand = ((grads >= threshold) & eligible & lucky).nonzero().squeeze(1);
    int64_t added = 0;
    if (cand.size(0) > 0 && cell > 0) {
      const torch::Tensor parents = torch::div(cand, k, "floor");
      const torch::Tensor cells = GridOf(positions_of(cand, parents), cell);
      const torch::Tensor occupied = GridOf(model.anchors(), cell);  // with the anchors added at coarser levels
      const CellKeys keys({&cells, &occupied});
      // The distinct cells in lexicographic order and each candidate's among them, as
      // torch::unique_dim(cells, 0) gives them, from one int64 key per cell (unique_dim compared
      // rows one by one: 1.1 us a candidate). Not a structured binding: C++17 lambdas (scatter_max
      // below) cannot capture one (clang rejects it).
      const auto unique = torch::_unique2(keys.Encode(cells), /*sorted=*/true, /*return_inverse=*/true);
      const torch::Tensor unique_cells = keys.Decode(std::get<0>(unique));
      const torch::Tensor inverse = std::get<1>(unique);
      const torch::Tensor free =
          NotOccupied(std::get<0>(unique), std::get<0>(torch::sort(keys.Encode(occupied))));
      torch::Tensor keep = free.nonzero().squeeze(1);
      if (opt.max_anchors > 0) {
        const int64_t room = std::max<int64_t>(0, opt.max_anchors - model.NumAnchors());
        if (keep.size(0) > room) {
          // Rank the free cells by the largest mean gradient among their candidates.
          const torch::Tensor cell_grad =
              torch::zeros({unique_cells.size(0)}, torch::kFloat64)
                  .scatter_reduce(0, inverse, grads.index_select(0, cand), "amax", /*include_self=*/true)
                  .index_select(0, keep);
          report.over_budget += keep.size(0) - room;
          keep = std::get<0>(torch::sort(keep.index_select(0, std::get<1>(torch::topk(cell_grad, room)))));
        }
      }
      added = keep.size(0);
      if (added > 0) {
        // Features of a new anchor: element-wise max over the candidates in its cell (scatter_max).
        const int64_t u = unique_cells.size(0);
        auto scatter_max = [&](const torch::Tensor& f) {
          torch::Tensor out = torch::full({u, f.size(1)}, -std::numeric_limits<float>::infinity());
          const torch::Tensor idx = inverse.unsqueeze(1).expand({-1, f.size(1)});
          return out.scatter_reduce(0, idx, f.index_select(0, parents), "amax", /*include_self=*/true)
              .index_select(0, keep);
        };
        const torch::Tensor new_pos = unique_cells.index_select(0, keep).to(torch::kFloat32) * cell;
        const torch::Tensor new_scale = torch::full({added, 5}, static_cast<float>(std::log(cell)));
        model.AddAnchors(new_pos, new_scale, scatter_max(feat), scatter_max(sem_feat));
      }
    }
    report.added_per_level[m] = added;
    report.added += added;
    if (m == 0 && added == 0 && opt.skip_finer_levels_if_coarse_empty) break;
  }

  // Statistics: reset the eligible offsets, zero rows for the new anchors.
  stats.offset_grad_accum.masked_fill_(eligible, 0);
  stats.offset_visits.masked_fill_(eligible, 0);
  const int64_t n1 = model.NumAnchors();
  stats.offset_grad_accum = torch::cat({stats.offset_grad_accum, torch::zeros({(n1 - n0) * k}, torch::kFloat64)});
  stats.offset_visits = torch::cat({stats.offset_visits, torch::zeros({(n1 - n0) * k}, torch::kFloat64)});
  stats.anchor_visits = torch::cat({stats.anchor_visits, torch::zeros({n1 - n0}, torch::kFloat64)});

  // Prune on current opacities (AtlasGS; Scaffold used accumulated opacity).
  const double visit_limit = opt.interval * opt.success_threshold;
  const torch::Tensor weak = (model.RawOpacities() < opt.min_opacity).all(1);
  const torch::Tensor prune = weak & (stats.anchor_visits > visit_limit);
  stats.anchor_visits.masked_fill_(stats.anchor_visits > visit_limit, 0);
  report.pruned = prune.sum().item<int64_t>();
  if (report.pruned > 0) {
    const torch::Tensor keep = ~prune;
    model.KeepAnchors(keep);
    const torch::Tensor keep_slots = keep.unsqueeze(1).expand({n1, k}).reshape({n1 * k});
    stats.offset_grad_accum = stats.offset_grad_accum.index_select(0, keep_slots.nonzero().squeeze(1));
    stats.offset_visits = stats.offset_visits.index_select(0, keep_slots.nonzero().squeeze(1));
    stats.anchor_visits = stats.anchor_visits.index_select(0, keep.nonzero().squeeze(1));
  }
  // Side effect of the reference's prune step: base log-scale clamped to <= 0.05.
  p.Param("scaling").slice(1, 3, 5).clamp_max_(opt.max_base_log_scale);
  report.anchors_after = model.NumAnchors();
  return report;
}

std::vector<uint8_t> LuckyDraws(std::mt19937_64& rng, int64_t n, double keep_below) {
  int exponent = 0;
  ATLASGS_CHECK(n >= 0 && keep_below > 0 && keep_below < 1 && std::frexp(keep_below, &exponent) == 0.5,
                "LuckyDraws: keep_below must be a power of two in (0, 1), got ", keep_below);
  // libstdc++ draws the uniform double as double(rng()) / 2^64 from one 64-bit output (then clamps a
  // result of 1 below it); with keep_below a power of two, comparing before the exact scaling by
  // 2^-64 decides alike. AnchorGrowth.LuckyDrawsMatchTheUniformDistribution checks it against the
  // distribution.
  std::vector<uint8_t> draw(n);
  const double threshold = std::ldexp(keep_below, 64);
  for (auto& d : draw) d = double(rng()) > threshold;
  return draw;
}

}  // namespace atlasgs
