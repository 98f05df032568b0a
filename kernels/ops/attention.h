// kernels/ops/attention.h — multi-head attention with exactly the semantics of PyTorch's
// nn.MultiheadAttention (packed in-projection, out_proj, self and cross attention, add_zero_attn,
// key padding mask, batch_first or not; kdim = vdim = E; dropout 0 / eval; need_weights=False),
// float32 forward and input-gradient backward side by side. The naive templates are in
// reference/attention_ref.h.
//
//   q = query·W_qᵀ + b_q,  k = key·W_kᵀ + b_k,  v = value·W_vᵀ + b_v     (W_q|W_k|W_v = in_proj_weight (3E, E))
//   add_zero_attn: a zero key and value appended after the projection (softmax over S + 1 logits)
//   per head h (columns [h·D, (h+1)·D), D = E/H):  P = softmax((q/√D)·kᵀ + mask),  ctx = P·v
//   y = ctx·W_outᵀ + b_out
//
// All projections are gemm_f32 calls on whole activations (self-attention projects q, k, v with one
// GEMM of width 3E, a shared key/value tensor with one of width 2E). In the forward, the per-head
// core runs the GEMM micro-kernels directly: k and v packed once per (b, h) (once per head when every
// batch item shares them), then per block of queries the transposed logits k·qᵀ → a softmax down their
// columns → P·v read in place from that block, while it is in L1 (attention.cpp, attend_packed). The
// backward's per-head products are gemm_f32 calls on strided head slices.
// (b, h) pairs are spread over OpenMP threads, each computed by one thread: results do not depend on
// the thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "kernels/arena.h"
#include "kernels/tensor.h"

namespace stacom {

// Sizes and flags of one attention call. Sequences: L queries, S keys/values per batch item.
struct MhaShape {
  int64_t batch = 1;           // B
  int64_t q_len = 0;           // L
  int64_t kv_len = 0;          // S (without the zero key)
  int64_t embed_dim = 0;       // E
  int64_t num_heads = 1;       // H
  bool batch_first = true;     // inputs (B, L, E) if true, else (L, B, E), as torch
  bool add_zero_attn = false;  // append a zero key/value after the in-projection

  int64_t head_dim() const { return embed_dim / num_heads; }              // D
  int64_t key_count() const { return kv_len + (add_zero_attn ? 1 : 0); }  // Sz, softmax width
  int64_t q_rows() const { return batch * q_len; }
  int64_t kv_rows() const { return batch * kv_len; }
  // Throws std::invalid_argument "<who>: ..." for non-positive sizes or E not divisible by H.
  void validate(const char* who) const;
};

struct MhaWeights {
  const float* in_proj_weight = nullptr;   // (3E, E): rows [0, E) W_q, [E, 2E) W_k, [2E, 3E) W_v
  const float* in_proj_bias = nullptr;     // (3E) or nullptr
  const float* out_proj_weight = nullptr;  // (E, E)
  const float* out_proj_bias = nullptr;    // (E) or nullptr
};

// Which inputs are one tensor: decides the fused projections and how input gradients combine.
enum class MhaInputs : uint8_t {
  SelfAttention,   // query, key and value are one tensor (the release's SA, TransformerEncoderLayer)
  SharedKeyValue,  // key and value are one tensor (the release's CA/OCA blocks)
  Distinct,        // three tensors
};

// A projected activation seen per position: element (batch b, position t, column e) is
// data[b·batch_stride + t·row_stride + e]. Covers batch-first and sequence-first storage and the
// column blocks of a fused projection (k of a fused qkv starts at column E).
struct SeqView {
  float* data = nullptr;
  int64_t batch_stride = 0;
  int64_t row_stride = 0;
  float* at(int64_t b, int64_t t) const { return data + b * batch_stride + t * row_stride; }
};

// What the forward keeps for the backward (arena memory, valid until the arena's reset).
struct MhaSaved {
  SeqView q, k, v;         // projected q (B, L, E) and k, v (B, S, E) in the inputs' layout
  float* probs = nullptr;  // (B, H, L, Sz) softmax probabilities (masked entries exactly 0)
};

// y = MHA(query, key, value): query and y (B·L, E), key and value (B·S, E), contiguous in torch's
// layout. For SelfAttention pass the one tensor as all three (key/value pointers are ignored; needs
// q_len == kv_len), for SharedKeyValue as key and value. key_padding_mask: (B, S), nonzero = ignore
// that key, or nullptr. Without add_zero_attn a batch item whose keys are all masked throws
// std::invalid_argument (torch would return NaN). Temporaries and, with `saved`, the buffers the
// backward needs come from `arena`; saved == nullptr is the inference path (the probabilities live
// only in per-thread scratch, q/k/v are dropped with the arena).
void mha_forward_f32(const MhaShape& shape, const MhaWeights& w, MhaInputs inputs, const float* query, const float* key,
                     const float* value, const uint8_t* key_padding_mask, float* y, Arena& arena, MhaSaved* saved);

// Input gradients for the output gradient dy (B·L, E): ADDS into dquery (B·L, E), dkey and
// dvalue (B·S, E); nullptr skips one. SelfAttention: dquery receives the sum over the three uses
// (dkey, dvalue ignored). SharedKeyValue: dkey receives key's and value's (dvalue ignored).
void mha_backward_f32(const MhaShape& shape, const MhaWeights& w, MhaInputs inputs, const MhaSaved& saved,
                      const float* dy, float* dquery, float* dkey, float* dvalue, Arena& arena);

// The attention core on already projected q (B, L, ·), k, v (B, S, ·) views: per head
// P = softmax((q/√D)·kᵀ + mask) and ctx = P·v written into the ctx view. probs: (B, H, L, Sz) to keep
// the probabilities, or nullptr (per-thread scratch from `arena`). Exposed for the benchmarks and for
// callers that project keys/values once and reuse them (the two persons share the object's K/V).
void attention_core_forward_f32(const MhaShape& shape, SeqView q, SeqView k, SeqView v, const uint8_t* key_padding_mask,
                                float* probs, SeqView ctx, Arena& arena);

// The same core for the batch items [b0, b1) only, on the calling thread alone (no OpenMP region):
// for callers that split the work over their own threads. scratch: attention_core_scratch_floats(shape)
// floats, 64-byte aligned, private to the calling thread. Same bits as attention_core_forward_f32.
int64_t attention_core_scratch_floats(const MhaShape& shape);
void attention_core_serial_f32(const MhaShape& shape, SeqView q, SeqView k, SeqView v, const uint8_t* key_padding_mask,
                               float* probs, SeqView ctx, int64_t b0, int64_t b1, float* scratch);

// The Tensor-level form: weights as PyTorch stores them (state_dict names of nn.MultiheadAttention).
struct MhaParams {
  Tensor in_proj_weight;   // (3E, E)
  Tensor in_proj_bias;     // (3E), or empty for bias=False
  Tensor out_proj_weight;  // (E, E)  out_proj.weight
  Tensor out_proj_bias;    // (E), or empty
  int64_t num_heads = 1;
  bool batch_first = true;
  bool add_zero_attn = false;
};

// The MhaParams of an nn.MultiheadAttention stored under `prefix` with torch's state_dict names:
// prefix.in_proj_weight, prefix.in_proj_bias, prefix.out_proj.weight, prefix.out_proj.bias, each looked
// up with `tensor` (which throws for a missing name).
MhaParams mha_params_from_state_dict(const std::function<const Tensor&(const std::string&)>& tensor,
                                     const std::string& prefix, int64_t num_heads, bool add_zero_attn,
                                     bool batch_first = true);

// Checks every tensor's shape against query (B, L, E) / (L, B, E) and key, value (B, S, E) / (S, B, E)
// and returns the call's MhaShape; throws std::invalid_argument "<who>: <tensor>: ..." on a mismatch.
MhaShape mha_shape_for(const MhaParams& p, const Shape& query, const Shape& key, const Shape& value, const char* who);
// Raw pointers of p's (contiguous) weights; throws if one is not contiguous.
MhaWeights mha_weights_of(const MhaParams& p, const char* who);

// Inference-only MHA (no saved buffers): y gets query's shape (allocated from `arena` when empty,
// else must have that shape and be contiguous). Pass the same Tensor (same data) as query, key and
// value for self-attention, as key and value for shared keys/values: the projections fuse.
// key_padding_mask: (B, S), nonzero = ignore, or nullptr.
void mha_inference_f32(const MhaParams& p, const Tensor& query, const Tensor& key, const Tensor& value,
                       const uint8_t* key_padding_mask, Tensor& y, Arena& arena);

}  // namespace stacom
