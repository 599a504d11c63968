// Checkpoint archive helpers.
#pragma once

#include <torch/torch.h>

#include <string>

namespace atlasgs {

// Reads `key` into a fresh tensor. (InputArchive::read into a defined tensor re-targets that
// tensor's storage in place, which fails for tensors whose storage cannot be resized.)
inline torch::Tensor ReadTensor(torch::serialize::InputArchive& archive, const std::string& key) {
  torch::Tensor t;
  archive.read(key, t);
  return t;
}

}  // namespace atlasgs
