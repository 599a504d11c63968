#include "atlasgs/model/fused_decode.h"

#include <omp.h>

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

constexpr int kClasses = 4;
constexpr double kNormalizeEps = 1e-12;  // torch::nn::functional::normalize's default

template <typename S>
S Sigmoid(S x) {
  return S(1) / (S(1) + std::exp(-x));
}

template <typename S>
S* Ptr(const torch::Tensor& t) {
  return t.defined() ? t.data_ptr<S>() : nullptr;
}

// Output row of every slot (-1: not kept), in slot order; returns the number of kept slots.
int64_t KeptRows(const torch::Tensor& opacity_raw, torch::Tensor& rows) {
  const int64_t n = opacity_raw.numel();
  rows = torch::empty({n}, torch::kInt64);
  int64_t* r = rows.data_ptr<int64_t>();
  int64_t m = 0;
  AT_DISPATCH_FLOATING_TYPES(opacity_raw.scalar_type(), "KeptRows", [&] {
    const scalar_t* o = opacity_raw.data_ptr<scalar_t>();
    // tanh(x) > 0 exactly where x > 0 (tanh is odd, increasing, and keeps the sign of a tiny x), so
    // no tanh here; NaN compares false in both.
    for (int64_t s = 0; s < n; ++s) r[s] = o[s] > 0 ? m++ : -1;
  });
  return m;
}

template <typename S>
void Forward(const FusedDecodeInputs& in, const torch::Tensor& rows, double min_scale, DecodedSurfels& out) {
  const int64_t v = in.scaling.size(0), k = in.opacity_raw.size(1);
  const int64_t* ids = in.ids.data_ptr<int64_t>();
  const int64_t* row = rows.data_ptr<int64_t>();
  const S *a = Ptr<S>(in.anchors), *sc = Ptr<S>(in.scaling), *off = Ptr<S>(in.offset), *opr = Ptr<S>(in.opacity_raw),
          *cov = Ptr<S>(in.cov_raw), *col = Ptr<S>(in.color_raw), *sem = Ptr<S>(in.sem_raw);
  S *means = Ptr<S>(out.means), *scales = Ptr<S>(out.scales), *quats = Ptr<S>(out.quats),
    *opac = Ptr<S>(out.opacities), *colors = Ptr<S>(out.colors), *probs = Ptr<S>(out.semantics);
  int64_t *anchor_ids = out.anchor_ids.data_ptr<int64_t>(), *slot_ids = out.slot_ids.data_ptr<int64_t>();
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < v; ++i) {
    const S e3[3] = {std::exp(sc[5 * i]), std::exp(sc[5 * i + 1]), std::exp(sc[5 * i + 2])};
    const S e2[2] = {std::exp(sc[5 * i + 3]), std::exp(sc[5 * i + 4])};
    for (int64_t j = 0; j < k; ++j) {
      const int64_t s = i * k + j, m = row[s];
      if (m < 0) continue;
      opac[m] = std::tanh(opr[s]);
      for (int c = 0; c < 3; ++c) means[3 * m + c] = a[3 * i + c] + off[3 * s + c] * e3[c];
      const S* cs = cov + 6 * s;
      for (int c = 0; c < 2; ++c) scales[2 * m + c] = e2[c] * Sigmoid(cs[c]) + S(min_scale);
      const S norm = std::sqrt(cs[2] * cs[2] + cs[3] * cs[3] + cs[4] * cs[4] + cs[5] * cs[5]);
      const S denom = std::max(norm, S(kNormalizeEps));
      for (int c = 0; c < 4; ++c) quats[4 * m + c] = cs[2 + c] / denom;
      for (int c = 0; c < 3; ++c) colors[3 * m + c] = Sigmoid(col[3 * s + c]);
      const S* ls = sem + kClasses * s;
      const S top = std::max(std::max(ls[0], ls[1]), std::max(ls[2], ls[3]));
      S e[kClasses], sum = 0;
      for (int c = 0; c < kClasses; ++c) sum += (e[c] = std::exp(ls[c] - top));
      for (int c = 0; c < kClasses; ++c) probs[kClasses * m + c] = e[c] / sum;
      anchor_ids[m] = ids[i];
      slot_ids[m] = ids[i] * k + j;
    }
  }
}

struct Grads {
  torch::Tensor means, scales, quats, opacities, colors, semantics;  // [M, c], undefined = zero
};

template <typename S>
void Backward(const FusedDecodeInputs& in, const torch::Tensor& rows, const torch::Tensor& opacities, const Grads& g,
              variable_list& d) {
  const int64_t v = in.scaling.size(0), k = in.opacity_raw.size(1);
  const int64_t* row = rows.data_ptr<int64_t>();
  const S *sc = Ptr<S>(in.scaling), *off = Ptr<S>(in.offset), *cov = Ptr<S>(in.cov_raw),
          *col = Ptr<S>(in.color_raw), *sem = Ptr<S>(in.sem_raw);
  const S *gm = Ptr<S>(g.means), *gs = Ptr<S>(g.scales), *gq = Ptr<S>(g.quats), *go = Ptr<S>(g.opacities),
          *gc = Ptr<S>(g.colors), *gp = Ptr<S>(g.semantics);
  const S* opac = Ptr<S>(opacities);  // the forward's tanh(opacity_raw), per kept slot
  S *d_sc = Ptr<S>(d[0]), *d_off = Ptr<S>(d[1]), *d_opr = Ptr<S>(d[2]), *d_cov = Ptr<S>(d[3]), *d_col = Ptr<S>(d[4]),
    *d_sem = Ptr<S>(d[5]);
  auto zero = [](S* p, int64_t count) { std::fill(p, p + count, S(0)); };
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < v; ++i) {
    const S e3[3] = {std::exp(sc[5 * i]), std::exp(sc[5 * i + 1]), std::exp(sc[5 * i + 2])};
    const S e2[2] = {std::exp(sc[5 * i + 3]), std::exp(sc[5 * i + 4])};
    S acc[5] = {0, 0, 0, 0, 0};
    for (int64_t j = 0; j < k; ++j) {
      const int64_t s = i * k + j, m = row[s];
      // Every slot's gradient rows are written here (the outputs are not zero-filled first): zeros
      // for a dropped slot (it has no output) and for an output without a gradient.
      const bool kept = m >= 0;
      d_opr[s] = kept && go ? go[m] * (S(1) - opac[m] * opac[m]) : S(0);
      if (kept && gm)
        for (int c = 0; c < 3; ++c) {
          d_off[3 * s + c] = gm[3 * m + c] * e3[c];
          acc[c] += gm[3 * m + c] * off[3 * s + c] * e3[c];
        }
      else
        zero(d_off + 3 * s, 3);
      const S* cs = cov + 6 * s;
      if (kept && gs)
        for (int c = 0; c < 2; ++c) {
          const S sig = Sigmoid(cs[c]);
          acc[3 + c] += gs[2 * m + c] * sig * e2[c];
          d_cov[6 * s + c] = gs[2 * m + c] * e2[c] * sig * (S(1) - sig);
        }
      else
        zero(d_cov + 6 * s, 2);
      if (kept && gq) {
        const S norm = std::sqrt(cs[2] * cs[2] + cs[3] * cs[3] + cs[4] * cs[4] + cs[5] * cs[5]);
        const S* g4 = gq + 4 * m;
        if (norm > S(kNormalizeEps)) {
          S dot = 0;
          for (int c = 0; c < 4; ++c) dot += g4[c] * cs[2 + c];
          for (int c = 0; c < 4; ++c) d_cov[6 * s + 2 + c] = (g4[c] - cs[2 + c] * dot / (norm * norm)) / norm;
        } else {
          for (int c = 0; c < 4; ++c) d_cov[6 * s + 2 + c] = g4[c] / S(kNormalizeEps);
        }
      } else {
        zero(d_cov + 6 * s + 2, 4);
      }
      if (kept && gc)
        for (int c = 0; c < 3; ++c) {
          const S y = Sigmoid(col[3 * s + c]);
          d_col[3 * s + c] = gc[3 * m + c] * y * (S(1) - y);
        }
      else
        zero(d_col + 3 * s, 3);
      if (kept && gp) {
        const S* ls = sem + kClasses * s;
        const S top = std::max(std::max(ls[0], ls[1]), std::max(ls[2], ls[3]));
        S p[kClasses], sum = 0, dot = 0;
        for (int c = 0; c < kClasses; ++c) sum += (p[c] = std::exp(ls[c] - top));
        for (int c = 0; c < kClasses; ++c) dot += gp[kClasses * m + c] * (p[c] /= sum);
        for (int c = 0; c < kClasses; ++c) d_sem[kClasses * s + c] = p[c] * (gp[kClasses * m + c] - dot);
      } else {
        zero(d_sem + kClasses * s, kClasses);
      }
    }
    for (int c = 0; c < 5; ++c) d_sc[5 * i + c] = acc[c];
  }
}

FusedDecodeInputs Contiguous(const FusedDecodeInputs& in) {
  return {in.ids.contiguous(),         in.anchors.contiguous(), in.scaling.contiguous(),
          in.offset.contiguous(),      in.opacity_raw.contiguous(), in.cov_raw.contiguous(),
          in.color_raw.contiguous(),   in.sem_raw.contiguous()};
}

class FusedDecodeFunction : public torch::autograd::Function<FusedDecodeFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, torch::Tensor scaling, torch::Tensor offset,
                               torch::Tensor opacity_raw, torch::Tensor cov_raw, torch::Tensor color_raw,
                               torch::Tensor sem_raw, torch::Tensor anchors, torch::Tensor ids, double min_scale) {
    const FusedDecodeInputs in =
        Contiguous({ids, anchors, scaling, offset, opacity_raw, cov_raw, color_raw, sem_raw});
    torch::Tensor rows;
    const int64_t m = KeptRows(in.opacity_raw, rows);
    const auto opts = scaling.options();
    DecodedSurfels out;
    out.means = torch::empty({m, 3}, opts);
    out.scales = torch::empty({m, 2}, opts);
    out.quats = torch::empty({m, 4}, opts);
    out.opacities = torch::empty({m}, opts);
    out.colors = torch::empty({m, 3}, opts);
    out.semantics = torch::empty({m, kClasses}, opts);
    out.anchor_ids = torch::empty({m}, torch::kInt64);
    out.slot_ids = torch::empty({m}, torch::kInt64);
    if (scaling.scalar_type() == torch::kFloat32)
      Forward<float>(in, rows, min_scale, out);
    else
      Forward<double>(in, rows, min_scale, out);
    ctx->save_for_backward(
        {in.scaling, in.offset, in.opacity_raw, in.cov_raw, in.color_raw, in.sem_raw, rows, out.opacities});
    ctx->mark_non_differentiable({out.anchor_ids, out.slot_ids});
    return {out.means, out.scales, out.quats, out.opacities, out.colors, out.semantics, out.anchor_ids, out.slot_ids};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const variable_list saved = ctx->get_saved_variables();
    FusedDecodeInputs in;
    in.scaling = saved[0];
    in.offset = saved[1];
    in.opacity_raw = saved[2];
    in.cov_raw = saved[3];
    in.color_raw = saved[4];
    in.sem_raw = saved[5];
    const torch::Tensor& rows = saved[6];
    const torch::Tensor& opacities = saved[7];
    auto grad = [&](int i) { return grads[i].defined() ? grads[i].contiguous() : torch::Tensor(); };
    const Grads g{grad(0), grad(1), grad(2), grad(3), grad(4), grad(5)};
    // Not zero-filled: the kernel writes every value (a separate fill was a second pass over 13 MB
    // at 20k visible anchors).
    variable_list d = {torch::empty_like(in.scaling), torch::empty_like(in.offset),  torch::empty_like(in.opacity_raw),
                       torch::empty_like(in.cov_raw), torch::empty_like(in.color_raw), torch::empty_like(in.sem_raw)};
    if (in.scaling.scalar_type() == torch::kFloat32)
      Backward<float>(in, rows, opacities, g, d);
    else
      Backward<double>(in, rows, opacities, g, d);
    return {d[0], d[1], d[2], d[3], d[4], d[5], torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

// Row ranges of V rows, one per thread (at least kMinRows rows each).
std::vector<std::pair<int64_t, int64_t>> RowChunks(int64_t v) {
  constexpr int64_t kMinRows = 1024;
  const int64_t chunks = std::max<int64_t>(1, std::min<int64_t>(at::get_num_threads(), v / kMinRows));
  std::vector<std::pair<int64_t, int64_t>> r;
  for (int64_t c = 0; c < chunks; ++c) r.push_back({v * c / chunks, v * (c + 1) / chunks});
  return r;
}

// body(begin, end, chunk index) for every chunk, in parallel on torch's pool (the ops inside run
// single-threaded), without autograd: grad mode is per thread, and the pool's threads have it on.
template <typename Body>
void ForEachChunk(const std::vector<std::pair<int64_t, int64_t>>& chunks, Body body) {
  at::parallel_for(0, int64_t(chunks.size()), 1, [&](int64_t first, int64_t last) {
    torch::NoGradGuard no_grad;
    for (int64_t c = first; c < last; ++c) body(chunks[c].first, chunks[c].second, c);
  });
}

// g = 0 where the relu's output h is <= 0 (the unit was off), in one pass instead of a mask
// tensor and masked_fill_; g and h contiguous and of one shape.
void ReluBackwardInPlace(torch::Tensor& g, const torch::Tensor& h) {
  AT_DISPATCH_FLOATING_TYPES(g.scalar_type(), "ReluBackwardInPlace", [&] {
    scalar_t* gp = g.data_ptr<scalar_t>();
    const scalar_t* hp = h.data_ptr<scalar_t>();
    for (int64_t i = 0, n = g.numel(); i < n; ++i) gp[i] = hp[i] <= 0 ? scalar_t(0) : gp[i];  // NaN h keeps g
  });
}

class TwoLayerMlpFunction : public torch::autograd::Function<TwoLayerMlpFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor x_in, torch::Tensor w1, torch::Tensor b1,
                               torch::Tensor w2, torch::Tensor b2) {
    const torch::Tensor x = x_in.contiguous();
    const int64_t v = x.size(0);
    torch::Tensor hidden = torch::empty({v, w1.size(0)}, x.options());
    torch::Tensor y = torch::empty({v, w2.size(0)}, x.options());
    const torch::Tensor w1t = w1.t(), w2t = w2.t();
    ForEachChunk(RowChunks(v), [&](int64_t begin, int64_t end, int64_t) {
      torch::Tensor h = hidden.slice(0, begin, end), out = y.slice(0, begin, end);
      torch::addmm_out(h, b1, x.slice(0, begin, end), w1t);
      h.clamp_min_(0);
      torch::addmm_out(out, b2, h, w2t);
    });
    ctx->save_for_backward({x, w1, w2, hidden});
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const variable_list saved = ctx->get_saved_variables();
    const torch::Tensor &x = saved[0], &w1 = saved[1], &w2 = saved[2], &hidden = saved[3];
    const torch::Tensor gy = grads[0].contiguous();
    const int64_t v = x.size(0);
    const auto chunks = RowChunks(v);
    const int64_t n = int64_t(chunks.size());
    torch::Tensor gx = torch::empty_like(x);
    // Per chunk: the partial weight and bias gradients, summed below in chunk order.
    torch::Tensor gw1 = torch::empty({n, w1.size(0), w1.size(1)}, x.options());
    torch::Tensor gw2 = torch::empty({n, w2.size(0), w2.size(1)}, x.options());
    torch::Tensor gb1 = torch::empty({n, w1.size(0)}, x.options()), gb2 = torch::empty({n, w2.size(0)}, x.options());
    ForEachChunk(chunks, [&](int64_t begin, int64_t end, int64_t c) {
      const torch::Tensor h = hidden.slice(0, begin, end), g = gy.slice(0, begin, end);
      torch::Tensor gh = torch::mm(g, w2);
      ReluBackwardInPlace(gh, h);
      torch::Tensor gx_rows = gx.slice(0, begin, end), gw1_c = gw1[c], gw2_c = gw2[c], gb1_c = gb1[c], gb2_c = gb2[c];
      torch::mm_out(gx_rows, gh, w1);
      torch::mm_out(gw2_c, g.t(), h);
      torch::mm_out(gw1_c, gh.t(), x.slice(0, begin, end));
      torch::sum_out(gb2_c, g, {0});
      torch::sum_out(gb1_c, gh, {0});
    });
    return {gx, gw1.sum(0), gb1.sum(0), gw2.sum(0), gb2.sum(0)};
  }
};

// Row r of `d` ([N, ...]) = row source[r] of `g` ([V, ...]), or zeros where source[r] < 0.
template <typename S>
void ScatterRows(const torch::Tensor& g, const std::vector<int64_t>& source, torch::Tensor& d) {
  const int64_t n = d.size(0), width = n > 0 ? d.numel() / n : 0;
  const S* src = g.data_ptr<S>();
  S* dst = d.data_ptr<S>();
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < n; ++r) {
    S* row = dst + r * width;
    if (source[r] < 0)
      std::fill(row, row + width, S(0));
    else
      std::copy(src + source[r] * width, src + (source[r] + 1) * width, row);
  }
}

// Rows `ids` of a [N, ...] table. The backward writes every row of the table's gradient once, in
// parallel: the gathered row's gradient where the row was gathered, zeros elsewhere. torch's
// index_select backward zero-fills the whole table and then index_add_s the rows (serially); with
// the fused decode's own zero fills that was ~2 ms of a 7.3 ms decode backward at 34k anchors.
// Rows gathered more than once (the decoder's ids are unique; callers need not be) take the
// index_add_ path, which sums them.
class GatherRowsFunction : public torch::autograd::Function<GatherRowsFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor table, torch::Tensor ids) {
    ctx->save_for_backward({ids});
    ctx->saved_data["rows"] = table.size(0);
    torch::NoGradGuard no_grad;
    return table.index_select(0, ids);
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const torch::Tensor ids = ctx->get_saved_variables()[0].contiguous();
    const int64_t n = ctx->saved_data["rows"].toInt(), v = ids.numel();
    const torch::Tensor g = grads[0].contiguous();
    std::vector<int64_t> source(n, -1);  // gathered row of each table row
    const int64_t* id = ids.data_ptr<int64_t>();
    bool repeated = false;
    for (int64_t p = 0; p < v && !repeated; ++p) {
      repeated = source[id[p]] >= 0;
      source[id[p]] = p;
    }
    std::vector<int64_t> sizes = g.sizes().vec();
    sizes[0] = n;
    if (repeated) return {torch::zeros(sizes, g.options()).index_add_(0, ids, g), torch::Tensor()};
    torch::Tensor d = torch::empty(sizes, g.options());
    if (g.scalar_type() == torch::kFloat32)
      ScatterRows<float>(g, source, d);
    else
      ScatterRows<double>(g, source, d);
    return {d, torch::Tensor()};
  }
};

}  // namespace

torch::Tensor GatherRows(const torch::Tensor& table, const torch::Tensor& ids) {
  ATLASGS_CHECK(table.dim() >= 1 && ids.dim() == 1 && ids.scalar_type() == torch::kInt64,
                "GatherRows: a table [N, ...] and int64 ids [V]");
  const torch::Tensor t = table.contiguous();
  // Ids outside [0, N) are refused by the forward's index_select, before any backward.
  return t.requires_grad() ? GatherRowsFunction::apply(t, ids) : t.index_select(0, ids);
}

torch::Tensor TwoLayerMlp(const torch::Tensor& x, const torch::Tensor& w1, const torch::Tensor& b1,
                          const torch::Tensor& w2, const torch::Tensor& b2) {
  ATLASGS_CHECK(x.dim() == 2 && w1.dim() == 2 && w2.dim() == 2 && x.size(1) == w1.size(1) &&
                    w2.size(1) == w1.size(0) && b1.numel() == w1.size(0) && b2.numel() == w2.size(0),
                "TwoLayerMlp: shapes x [V, in], w1 [h, in], b1 [h], w2 [out, h], b2 [out] do not fit");
  return TwoLayerMlpFunction::apply(x, w1, b1, w2, b2);
}

DecodedSurfels FusedDecode(const FusedDecodeInputs& in, double min_scale) {
  const int64_t v = in.scaling.size(0);
  ATLASGS_CHECK(in.opacity_raw.dim() == 2 && in.opacity_raw.size(0) == v, "FusedDecode: opacity_raw must be [V, K]");
  const int64_t k = in.opacity_raw.size(1);
  ATLASGS_CHECK(in.ids.numel() == v && in.ids.scalar_type() == torch::kInt64, "FusedDecode: ids must be [V] int64");
  ATLASGS_CHECK(in.anchors.numel() == 3 * v && in.scaling.numel() == 5 * v && in.offset.numel() == 3 * v * k &&
                    in.cov_raw.numel() == 6 * v * k && in.color_raw.numel() == 3 * v * k &&
                    in.sem_raw.numel() == kClasses * v * k,
                "FusedDecode: inputs of inconsistent sizes for ", v, " anchors with ", k, " offsets");
  const auto dtype = in.scaling.scalar_type();
  ATLASGS_CHECK(dtype == torch::kFloat32 || dtype == torch::kFloat64, "FusedDecode: float32 or float64 inputs");
  for (const torch::Tensor* t : {&in.anchors, &in.offset, &in.opacity_raw, &in.cov_raw, &in.color_raw, &in.sem_raw})
    ATLASGS_CHECK(t->scalar_type() == dtype, "FusedDecode: inputs of mixed dtypes");
  variable_list r = FusedDecodeFunction::apply(in.scaling, in.offset, in.opacity_raw, in.cov_raw, in.color_raw,
                                               in.sem_raw, in.anchors, in.ids, min_scale);
  DecodedSurfels out;
  out.means = r[0];
  out.scales = r[1];
  out.quats = r[2];
  out.opacities = r[3];
  out.colors = r[4];
  out.semantics = r[5];
  out.anchor_ids = r[6];
  out.slot_ids = r[7];
  return out;
}

}  // namespace atlasgs
