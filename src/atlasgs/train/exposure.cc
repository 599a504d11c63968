#include "atlasgs/train/exposure.h"

#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"
#include "atlasgs/util/serialize.h"

namespace atlasgs {
namespace {
constexpr const char* kParam = "exposure/affine";

torch::Tensor Identity34() { return torch::cat({torch::eye(3), torch::zeros({3, 1})}, 1); }
}  // namespace

ExposureCompensation::ExposureCompensation(const ExposureOptions& options, int num_frames,
                                           const std::vector<int>& train_frames)
    : options_(options) {
  if (!options_.enabled) return;
  ATLASGS_CHECK(num_frames > 0 && !train_frames.empty(), "exposure compensation needs at least one training frame");
  is_train_.assign(num_frames, false);
  for (int f : train_frames) {
    ATLASGS_CHECK(f >= 0 && f < num_frames, "exposure compensation: training frame ", f, " out of range");
    is_train_[f] = true;
  }
  train_frames_ = torch::tensor(std::vector<int64_t>(train_frames.begin(), train_frames.end()), torch::kInt64);
  params_.Add(kParam, torch::zeros({num_frames, 3, 4}, torch::kFloat32), options_.lr.At(0));
}

torch::Tensor ExposureCompensation::Transform(int frame) const {
  if (!options_.enabled || !is_train_[frame]) return Identity34();
  return Identity34() + params_.Param(kParam)[frame];
}

torch::Tensor ExposureCompensation::Apply(int frame, const torch::Tensor& color) const {
  if (!options_.enabled || !is_train_[frame]) return color;
  const torch::Tensor t = Transform(frame);
  return torch::matmul(color, t.narrow(1, 0, 3).transpose(0, 1)) + t.select(1, 3);
}

void ExposureCompensation::Prepare(double progress) {
  if (options_.enabled) params_.SetLr(kParam, options_.lr.At(progress));
}

void ExposureCompensation::Step() {
  if (!options_.enabled) return;
  params_.Step();
  torch::NoGradGuard no_grad;
  torch::Tensor& deviation = params_.Param(kParam);
  const torch::Tensor train = deviation.index_select(0, train_frames_);
  deviation.index_copy_(0, train_frames_, train - train.mean(0, /*keepdim=*/true));
}

void ExposureCompensation::Save(torch::serialize::OutputArchive& archive) const {
  if (options_.enabled) params_.Save(archive);
}

void ExposureCompensation::Load(torch::serialize::InputArchive& archive) {
  if (!options_.enabled) return;
  if (!Adam::Saved(archive, kParam)) {
    LogWarning("the checkpoint has no per-view exposure transforms; they start at the identity");
    return;
  }
  params_.Load(archive);
}

}  // namespace atlasgs
