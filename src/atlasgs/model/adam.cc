#include "atlasgs/model/adam.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "atlasgs/util/cpu_dispatch.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/serialize.h"

namespace atlasgs {
namespace {

struct AdamStepConstants {
  double beta1, beta2, step_size, sqrt_bc2, eps;  // step_size = lr / bc1; no parameter update where it is 0
};

// One pass over elements [begin, end) of a parameter instead of torch's eight (and two temporaries):
// the moments, then, with a step size, p -= step_size m / (sqrt(v) / sqrt(bc2) + eps), in
// torch.optim.Adam's order of operations.
template <typename S>
ATLASGS_CPU_CLONES void AdamRange(S* __restrict p, S* __restrict m, S* __restrict v, const S* __restrict g,
                                  int64_t begin, int64_t end, AdamStepConstants c) {
  const S b1 = S(c.beta1), b2 = S(c.beta2), one_b1 = S(1 - c.beta1), one_b2 = S(1 - c.beta2);
  for (int64_t i = begin; i < end; ++i) {
    m[i] = m[i] * b1 + g[i] * one_b1;
    v[i] = v[i] * b2 + g[i] * g[i] * one_b2;
  }
  if (c.step_size == 0) return;
  const S step = S(c.step_size), sqrt_bc2 = S(c.sqrt_bc2), eps = S(c.eps);
  for (int64_t i = begin; i < end; ++i) p[i] -= step * m[i] / (std::sqrt(v[i]) / sqrt_bc2 + eps);
}

template <typename S>
void AdamUpdate(S* p, S* m, S* v, const S* g, int64_t n, const AdamStepConstants& c) {
  constexpr int64_t kChunk = 1 << 14;
#pragma omp parallel for schedule(static) if (n > kChunk)
  for (int64_t begin = 0; begin < n; begin += kChunk) AdamRange<S>(p, m, v, g, begin, std::min(n, begin + kChunk), c);
}

// Whether g[begin, end) has a NaN or an infinity: |x| <= max is false for both. An OR of the
// comparisons vectorises, where a sum of the values (NaN and inf propagate) would stay a serial
// float chain, and could overflow on finite values.
template <typename S>
ATLASGS_CPU_CLONES bool RangeHasNonFinite(const S* __restrict g, int64_t begin, int64_t end) {
  constexpr S kMax = std::numeric_limits<S>::max();
  int bad = 0;
  for (int64_t i = begin; i < end; ++i) bad |= !(std::abs(g[i]) <= kMax);
  return bad != 0;
}

template <typename S>
bool HasNonFinite(const S* g, int64_t n) {
  constexpr int64_t kChunk = 1 << 15;
  bool bad = false;
#pragma omp parallel for schedule(static) if (n > kChunk) reduction(|| : bad)
  for (int64_t begin = 0; begin < n; begin += kChunk)
    bad = bad || RangeHasNonFinite<S>(g, begin, std::min(n, begin + kChunk));
  return bad;
}

}  // namespace

void Adam::Add(const std::string& name, torch::Tensor param, double lr) {
  ATLASGS_CHECK(!slots_.count(name), "Adam: parameter '", name, "' registered twice");
  Slot s;
  s.param = param.detach().requires_grad_(true);
  s.exp_avg = torch::zeros_like(s.param);
  s.exp_avg_sq = torch::zeros_like(s.param);
  s.lr = lr;
  slots_[name] = std::move(s);
}

Adam::Slot& Adam::Get(const std::string& name) {
  auto it = slots_.find(name);
  ATLASGS_CHECK(it != slots_.end(), "Adam: unknown parameter '", name, "'");
  return it->second;
}
const Adam::Slot& Adam::Get(const std::string& name) const {
  auto it = slots_.find(name);
  ATLASGS_CHECK(it != slots_.end(), "Adam: unknown parameter '", name, "'");
  return it->second;
}

torch::Tensor& Adam::Param(const std::string& name) { return Get(name).param; }
const torch::Tensor& Adam::Param(const std::string& name) const { return Get(name).param; }

std::vector<std::string> Adam::Names() const {
  std::vector<std::string> names;
  for (const auto& [n, s] : slots_) names.push_back(n);
  return names;
}

void Adam::SetLr(const std::string& name, double lr) { Get(name).lr = lr; }
double Adam::Lr(const std::string& name) const { return Get(name).lr; }

void Adam::Step() {
  torch::NoGradGuard no_grad;
  for (auto& entry : slots_) {
    // Named references, not a structured binding: C++17 lets no lambda (the dispatch below)
    // capture a structured binding, and clang rejects it.
    const std::string& name = entry.first;
    Slot& s = entry.second;
    const torch::Tensor& g = s.param.grad();
    if (!g.defined()) continue;
    // PyTorch increments the step and updates the moments even when lr == 0; keep that so that
    // a parameter whose lr schedule starts later (the structure vector) sees the same state.
    ++s.step;
    const double bc1 = 1 - std::pow(options_.beta1, static_cast<double>(s.step));
    const double bc2 = 1 - std::pow(options_.beta2, static_cast<double>(s.step));
    const AdamStepConstants c{options_.beta1, options_.beta2, s.lr / bc1, std::sqrt(bc2), options_.eps};
    ATLASGS_CHECK(s.param.is_contiguous() && s.exp_avg.is_contiguous() && s.exp_avg_sq.is_contiguous(),
                  "Adam: parameter '", name, "' or its moments are not contiguous");
    const torch::Tensor grad = g.to(s.param.scalar_type()).contiguous();
    AT_DISPATCH_FLOATING_TYPES(s.param.scalar_type(), "AdamStep", [&] {
      AdamUpdate<scalar_t>(s.param.data_ptr<scalar_t>(), s.exp_avg.data_ptr<scalar_t>(),
                           s.exp_avg_sq.data_ptr<scalar_t>(), grad.data_ptr<scalar_t>(), s.param.numel(), c);
    });
  }
}

std::string Adam::FirstNonFiniteGradient() const {
  for (const auto& entry : slots_) {
    const torch::Tensor& g = entry.second.param.grad();
    if (!g.defined()) continue;
    const torch::Tensor c = g.contiguous();
    bool bad = false;
    AT_DISPATCH_FLOATING_TYPES(c.scalar_type(), "FirstNonFiniteGradient",
                               [&] { bad = HasNonFinite<scalar_t>(c.data_ptr<scalar_t>(), c.numel()); });
    if (bad) return entry.first;
  }
  return "";
}

void Adam::ZeroGrad() {
  for (auto& [name, s] : slots_) {
    if (s.param.grad().defined()) s.param.mutable_grad() = torch::Tensor();
  }
}

void Adam::KeepRows(const std::string& name, const torch::Tensor& keep_mask) {
  Slot& s = Get(name);
  ATLASGS_CHECK(keep_mask.size(0) == s.param.size(0), "Adam::KeepRows('", name, "'): mask has ", keep_mask.size(0),
                " rows, parameter ", s.param.size(0));
  const torch::Tensor idx = keep_mask.nonzero().squeeze(1);
  s.param = s.param.detach().index_select(0, idx).requires_grad_(true);
  s.exp_avg = s.exp_avg.index_select(0, idx);
  s.exp_avg_sq = s.exp_avg_sq.index_select(0, idx);
}

void Adam::AppendRows(const std::string& name, const torch::Tensor& rows) {
  Slot& s = Get(name);
  const torch::Tensor r = rows.detach().to(s.param.dtype());
  s.param = torch::cat({s.param.detach(), r}, 0).requires_grad_(true);
  s.exp_avg = torch::cat({s.exp_avg, torch::zeros_like(r)}, 0);
  s.exp_avg_sq = torch::cat({s.exp_avg_sq, torch::zeros_like(r)}, 0);
}

void Adam::ResetState(const std::string& name) {
  Slot& s = Get(name);
  s.exp_avg.zero_();
  s.exp_avg_sq.zero_();
  s.step = 0;
}

void Adam::Save(torch::serialize::OutputArchive& archive) const {
  for (const auto& [name, s] : slots_) {
    archive.write("adam/" + name + "/param", s.param.detach());
    archive.write("adam/" + name + "/exp_avg", s.exp_avg);
    archive.write("adam/" + name + "/exp_avg_sq", s.exp_avg_sq);
    archive.write("adam/" + name + "/step", torch::tensor(s.step, torch::kInt64));
    archive.write("adam/" + name + "/lr", torch::tensor(s.lr, torch::kFloat64));
  }
}

bool Adam::Saved(torch::serialize::InputArchive& archive, const std::string& name) {
  c10::IValue probe;
  return archive.try_read("adam/" + name + "/param", probe);
}

void Adam::Load(torch::serialize::InputArchive& archive) {
  for (auto& [name, s] : slots_) {
    const std::string prefix = "adam/" + name + "/";
    s.param = ReadTensor(archive, prefix + "param").detach().requires_grad_(true);
    s.exp_avg = ReadTensor(archive, prefix + "exp_avg");
    s.exp_avg_sq = ReadTensor(archive, prefix + "exp_avg_sq");
    s.step = ReadTensor(archive, prefix + "step").item<int64_t>();
    s.lr = ReadTensor(archive, prefix + "lr").item<double>();
  }
}

}  // namespace atlasgs
