// Adam over named parameters, with PyTorch's update rule (per-parameter step counts, bias
// correction, eps outside the square root), a learning rate per parameter, and row surgery that
// keeps parameters and their moments consistent when anchors are added or removed. Written here
// rather than using torch::optim::Adam because growing/pruning must rewrite the moment tensors.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

namespace atlasgs {

class Adam {
 public:
  struct Options {
    double beta1 = 0.9;
    double beta2 = 0.999;
    double eps = 1e-15;  // the reference's value (Scaffold-GS / AtlasGS)
  };

  Adam() = default;
  explicit Adam(Options options) : options_(options) {}

  // Registers a leaf tensor (made to require grad). Names are unique.
  void Add(const std::string& name, torch::Tensor param, double lr);
  bool Has(const std::string& name) const { return slots_.count(name) > 0; }
  torch::Tensor& Param(const std::string& name);
  const torch::Tensor& Param(const std::string& name) const;
  std::vector<std::string> Names() const;

  void SetLr(const std::string& name, double lr);
  double Lr(const std::string& name) const;

  // One update of every parameter that has a gradient; lr 0 skips the parameter entirely.
  void Step();
  void ZeroGrad();
  // The name of the first parameter (in name order) whose gradient holds a NaN or an infinity; ""
  // if there is none.
  std::string FirstNonFiniteGradient() const;

  // Row surgery along dim 0 (parameters and moments alike).
  void KeepRows(const std::string& name, const torch::Tensor& keep_mask);
  void AppendRows(const std::string& name, const torch::Tensor& rows);  // new moments are 0
  void ResetState(const std::string& name);                             // moments and step to 0

  // Checkpointing: parameters, moments, steps and learning rates.
  void Save(torch::serialize::OutputArchive& archive) const;
  void Load(torch::serialize::InputArchive& archive);
  // Whether `archive` holds a saved parameter `name` (older checkpoints may lack a group).
  static bool Saved(torch::serialize::InputArchive& archive, const std::string& name);

 private:
  struct Slot {
    torch::Tensor param, exp_avg, exp_avg_sq;
    int64_t step = 0;
    double lr = 0;
  };
  Slot& Get(const std::string& name);
  const Slot& Get(const std::string& name) const;

  Options options_;
  std::map<std::string, Slot> slots_;
};

}  // namespace atlasgs
