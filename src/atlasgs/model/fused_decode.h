// The per-slot part of the anchor decoder (atlasgs-reference.md §2) in one multi-threaded pass with
// a hand-written backward: from the raw MLP outputs of V visible anchors with K offsets each, the
// activations (tanh opacity, sigmoid colour, softmax semantics, sigmoid-scaled base scales,
// normalised quaternions), the surfel centres a + offset * exp(scaling[0:3]) and the selection of
// the slots whose opacity is > 0. It replaces ~40 torch ops (each allocating its [V*K, c] result)
// and their autograd nodes; AnchorModel::Decode keeps the torch version as the reference
// (anchor.fused_decode=false), and the tests compare both, values and gradients.
#pragma once

#include <torch/torch.h>

#include "atlasgs/model/anchor_model.h"

namespace atlasgs {

struct FusedDecodeInputs {
  torch::Tensor ids;          // [V] int64 anchor indices (no gradient)
  torch::Tensor anchors;      // [V, 3] anchor positions (no gradient)
  torch::Tensor scaling;      // [V, 5] log scales: 3 for the offsets, 2 for the surfels
  torch::Tensor offset;       // [V, K, 3]
  torch::Tensor opacity_raw;  // [V, K] mlp_opacity output
  torch::Tensor cov_raw;      // [V, 6K] mlp_cov output: per slot 2 scale logits, 4 quaternion entries
  torch::Tensor color_raw;    // [V, 3K] mlp_color output
  torch::Tensor sem_raw;      // [V, 4K] mlp_sem output (4 classes)
};

// The kept slots (tanh(opacity_raw) > 0, NaN dropped) in slot order, as AnchorModel::Decode returns
// them: anchor_ids = ids[slot / K], slot_ids = ids[slot / K] * K + slot % K; visible_anchors is left
// to the caller. float32 or float64, all float inputs of one dtype, contiguous or not (made
// contiguous), on the CPU. Gradients flow to scaling, offset and the four raw outputs.
DecodedSurfels FusedDecode(const FusedDecodeInputs& in, double min_scale);

// table.index_select(0, ids) with a backward that writes each row of the table's gradient once, in
// parallel (zeros for the rows not gathered), instead of a zero fill and a serial index_add_.
// table float32 or float64 [N, ...], ids int64 [V] in [0, N); repeated ids are summed as
// index_select's backward sums them.
torch::Tensor GatherRows(const torch::Tensor& table, const torch::Tensor& ids);

// relu(x w1^T + b1) w2^T + b2 for x [V, in] as one autograd node whose forward and backward split
// the rows among the threads, each running its own single-threaded BLAS calls (OpenBLAS is held at
// one thread, util/threads.h, so torch's linear ran every matrix product of the decoder on one
// core). The weight gradients are the sum of the threads' partial products, in thread order.
torch::Tensor TwoLayerMlp(const torch::Tensor& x, const torch::Tensor& w1, const torch::Tensor& b1,
                          const torch::Tensor& w2, const torch::Tensor& b2);

}  // namespace atlasgs
