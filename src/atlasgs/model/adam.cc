#include "atlasgs/model/adam.h"

#include <cmath>

#include "atlasgs/util/error.h"
#include "atlasgs/util/serialize.h"

namespace atlasgs {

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
  for (auto& [name, s] : slots_) {
    const torch::Tensor& g = s.param.grad();
    if (!g.defined()) continue;
    // PyTorch increments the step and updates the moments even when lr == 0; keep that so that
    // a parameter whose lr schedule starts later (the structure vector) sees the same state.
    ++s.step;
    s.exp_avg.mul_(options_.beta1).add_(g, 1 - options_.beta1);
    s.exp_avg_sq.mul_(options_.beta2).addcmul_(g, g, 1 - options_.beta2);
    if (s.lr == 0) continue;
    const double bc1 = 1 - std::pow(options_.beta1, static_cast<double>(s.step));
    const double bc2 = 1 - std::pow(options_.beta2, static_cast<double>(s.step));
    const torch::Tensor denom = (s.exp_avg_sq.sqrt() / std::sqrt(bc2)).add_(options_.eps);
    s.param.addcdiv_(s.exp_avg, denom, -s.lr / bc1);
  }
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
