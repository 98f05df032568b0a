// kernels/autodiff/attention.h — the tape op of multi-head attention, nn.MultiheadAttention
// semantics (kernels and the exact semantics in kernels/ops/attention.h), fused: one node whose
// forward saves the projected q, k, v and the softmax probabilities, and whose backward gives the
// gradients of query, key and value.
#pragma once

#include <cstdint>

#include "kernels/ops/attention.h"
#include "kernels/tape.h"

namespace stacom {

// y = MHA(query, key, value) with weights p (plain Tensors: no weight gradients). query (B, L, E)
// (or (L, B, E) when !p.batch_first), key and value (B, S, E). Pass the same Var as query, key and
// value for self-attention, as key and value for the release's cross-attention: the projections fuse
// and gradients of a Var used several times accumulate. key_padding_mask: (B, S), nonzero = ignore,
// or nullptr; it is read during this call only.
Var multi_head_attention(Tape& tape, Var query, Var key, Var value, const MhaParams& p,
                         const uint8_t* key_padding_mask = nullptr);

}  // namespace stacom
