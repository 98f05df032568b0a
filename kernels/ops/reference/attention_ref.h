// kernels/ops/reference/attention_ref.h — naive multi-head attention with exactly the semantics of
// PyTorch's nn.MultiheadAttention (torch.nn.functional.multi_head_attention_forward, torch 1.13)
// for kdim = vdim = E, no bias_k/bias_v, no attn_mask, dropout 0, need_weights=False; templated on the
// scalar type so that gradient checks run it in double. The optimised kernels are in
// kernels/ops/attention.h (which also defines MhaShape).
//
// Forward, per batch b and head h (head h owns the columns [h·D, (h+1)·D) of q, k, v; D = E/H):
//   q = query·W_qᵀ + b_q,  k = key·W_kᵀ + b_k,  v = value·W_vᵀ + b_v   (W_q, W_k, W_v = rows of in_proj_weight)
//   add_zero_attn: an all-zero key and value appended AFTER the projection (logit 0, adds no value)
//   key_padding_mask[b, j] != 0: logit −inf (the zero key is never masked)
//   P = softmax((q/√D)·kᵀ + mask),  ctx = P·v,  y = ctx·W_outᵀ + b_out
// Inputs are in torch's layout: (B, L, E) when batch_first, else (L, B, E); y has the query's layout.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "kernels/ops/attention.h"
#include "kernels/ops/reference/softmax_ref.h"

namespace stacom {

template <class T>
struct MhaWeightsT {
  const T* in_proj_weight = nullptr;   // (3E, E)
  const T* in_proj_bias = nullptr;     // (3E) or nullptr
  const T* out_proj_weight = nullptr;  // (E, E)
  const T* out_proj_bias = nullptr;    // (E) or nullptr
};

namespace mha_ref_detail {

// Row index of (batch b, position t) in a torch-layout activation of `len` positions.
inline int64_t row(const MhaShape& s, int64_t b, int64_t t, int64_t len) {
  return s.batch_first ? b * len + t : t * s.batch + b;
}

// out (rows, E) = in (rows, E)·W[w0:w0+E]ᵀ + bias[w0:w0+E]
template <class T>
void project(const T* in, int64_t rows, int64_t E, const T* W, const T* bias, int64_t w0, T* out) {
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t o = 0; o < E; ++o) {
      T acc = 0;
      for (int64_t i = 0; i < E; ++i) acc += in[r * E + i] * W[(w0 + o) * E + i];
      out[r * E + o] = acc + (bias ? bias[w0 + o] : T(0));
    }
}

// Projected q, k, v and the probabilities P (B, H, L, Sz), recomputed by forward and backward alike.
template <class T>
struct Forward {
  std::vector<T> q, k, v, probs, ctx;  // q, ctx: (B·L, E); k, v: (B·S, E) in the inputs' row order
};

template <class T>
Forward<T> run_forward(const MhaShape& s, const MhaWeightsT<T>& w, const T* query, const T* key, const T* value,
                       const uint8_t* key_padding_mask) {
  const int64_t E = s.embed_dim, H = s.num_heads, D = s.head_dim(), L = s.q_len, S = s.kv_len, Sz = s.key_count();
  Forward<T> f;
  f.q.resize(size_t(s.q_rows() * E));
  f.k.resize(size_t(s.kv_rows() * E));
  f.v.resize(size_t(s.kv_rows() * E));
  project(query, s.q_rows(), E, w.in_proj_weight, w.in_proj_bias, 0, f.q.data());
  project(key, s.kv_rows(), E, w.in_proj_weight, w.in_proj_bias, E, f.k.data());
  project(value, s.kv_rows(), E, w.in_proj_weight, w.in_proj_bias, 2 * E, f.v.data());
  f.probs.assign(size_t(s.batch * H * L * Sz), T(0));
  f.ctx.assign(size_t(s.q_rows() * E), T(0));
  const T scale = T(1) / std::sqrt(T(D));
  std::vector<T> logits(static_cast<size_t>(Sz));
  for (int64_t b = 0; b < s.batch; ++b)
    for (int64_t h = 0; h < H; ++h)
      for (int64_t i = 0; i < L; ++i) {
        const T* qi = &f.q[size_t(row(s, b, i, L) * E + h * D)];
        for (int64_t j = 0; j < Sz; ++j) {
          if (j == S) {  // the zero key: q·0 = 0
            logits[size_t(j)] = 0;
            continue;
          }
          const T* kj = &f.k[size_t(row(s, b, j, S) * E + h * D)];
          T dot = 0;
          for (int64_t d = 0; d < D; ++d) dot += qi[d] * scale * kj[d];  // (q/√D)·k as torch
          const bool masked = key_padding_mask && key_padding_mask[b * S + j];
          logits[size_t(j)] = masked ? -std::numeric_limits<T>::infinity() : dot;
        }
        T* p = &f.probs[size_t(((b * H + h) * L + i) * Sz)];
        softmax_forward_ref(logits.data(), 1, Sz, p);
        T* ci = &f.ctx[size_t(row(s, b, i, L) * E + h * D)];
        for (int64_t j = 0; j < S; ++j) {  // the zero value adds nothing
          const T* vj = &f.v[size_t(row(s, b, j, S) * E + h * D)];
          for (int64_t d = 0; d < D; ++d) ci[d] += p[j] * vj[d];
        }
      }
  return f;
}

}  // namespace mha_ref_detail

// y: the query's layout (B·L rows of E). key_padding_mask: (B, S) or nullptr. probs_out: (B, H, L, Sz) or nullptr.
template <class T>
void mha_forward_ref(const MhaShape& s, const MhaWeightsT<T>& w, const T* query, const T* key, const T* value,
                     const uint8_t* key_padding_mask, T* y, T* probs_out = nullptr) {
  s.validate("mha_forward_ref");
  const auto f = mha_ref_detail::run_forward(s, w, query, key, value, key_padding_mask);
  mha_ref_detail::project(f.ctx.data(), s.q_rows(), s.embed_dim, w.out_proj_weight, w.out_proj_bias, 0, y);
  if (probs_out)
    for (size_t i = 0; i < f.probs.size(); ++i) probs_out[i] = f.probs[i];
}

// Input gradients of the forward above for the output gradient dy (the query's layout). ADDS into
// dquery (B·L, E), dkey, dvalue (B·S, E); any may be nullptr; they may alias (self-attention passes
// one buffer three times and gets the sum over the three uses, as autograd accumulates it).
// Each line inverts the forward line named in its comment.
template <class T>
void mha_backward_ref(const MhaShape& s, const MhaWeightsT<T>& w, const T* query, const T* key, const T* value,
                      const uint8_t* key_padding_mask, const T* dy, T* dquery, T* dkey, T* dvalue) {
  using mha_ref_detail::row;
  s.validate("mha_backward_ref");
  const int64_t E = s.embed_dim, H = s.num_heads, D = s.head_dim(), L = s.q_len, S = s.kv_len, Sz = s.key_count();
  const auto f = mha_ref_detail::run_forward(s, w, query, key, value, key_padding_mask);
  const T scale = T(1) / std::sqrt(T(D));
  // y = ctx·W_outᵀ + b  →  dctx = dy·W_out
  std::vector<T> dctx(size_t(s.q_rows() * E), T(0));
  for (int64_t r = 0; r < s.q_rows(); ++r)
    for (int64_t i = 0; i < E; ++i) {
      T acc = 0;
      for (int64_t o = 0; o < E; ++o) acc += dy[r * E + o] * w.out_proj_weight[o * E + i];
      dctx[size_t(r * E + i)] = acc;
    }
  std::vector<T> dq(size_t(s.q_rows() * E), T(0)), dk(size_t(s.kv_rows() * E), T(0)), dv(size_t(s.kv_rows() * E), T(0)),
      dp(static_cast<size_t>(Sz));
  for (int64_t b = 0; b < s.batch; ++b)
    for (int64_t h = 0; h < H; ++h)
      for (int64_t i = 0; i < L; ++i) {
        const T* p = &f.probs[size_t(((b * H + h) * L + i) * Sz)];
        const T* dci = &dctx[size_t(row(s, b, i, L) * E + h * D)];
        // ctx_i = Σ_j P_ij v_j  →  dP_ij = dctx_i·v_j,  dv_j += P_ij·dctx_i (the zero value: dP = 0)
        for (int64_t j = 0; j < Sz; ++j) {
          dp[size_t(j)] = 0;
          if (j == S) continue;
          const T* vj = &f.v[size_t(row(s, b, j, S) * E + h * D)];
          T* dvj = &dv[size_t(row(s, b, j, S) * E + h * D)];
          for (int64_t d = 0; d < D; ++d) {
            dp[size_t(j)] += dci[d] * vj[d];
            dvj[d] += p[j] * dci[d];
          }
        }
        // P = softmax(logits)  →  dlogits = P ⊙ (dP − Σ P·dP)
        std::vector<T> dlogit(size_t(Sz), T(0));
        softmax_backward_ref(p, dp.data(), 1, Sz, dlogit.data());
        // logit_ij = (q_i/√D)·k_j  →  dq_i += dlogit_ij·k_j/√D,  dk_j += dlogit_ij·q_i/√D (masked: P = 0)
        const T* qi = &f.q[size_t(row(s, b, i, L) * E + h * D)];
        T* dqi = &dq[size_t(row(s, b, i, L) * E + h * D)];
        for (int64_t j = 0; j < S; ++j) {
          const T* kj = &f.k[size_t(row(s, b, j, S) * E + h * D)];
          T* dkj = &dk[size_t(row(s, b, j, S) * E + h * D)];
          for (int64_t d = 0; d < D; ++d) {
            dqi[d] += dlogit[size_t(j)] * scale * kj[d];
            dkj[d] += dlogit[size_t(j)] * scale * qi[d];
          }
        }
      }
  // q = query·W_qᵀ + b_q (and k, v likewise)  →  dquery += dq·W_q
  auto back_project = [&](const std::vector<T>& dproj, int64_t rows, int64_t w0, T* dinput) {
    if (!dinput) return;
    for (int64_t r = 0; r < rows; ++r)
      for (int64_t i = 0; i < E; ++i) {
        T acc = 0;
        for (int64_t o = 0; o < E; ++o) acc += dproj[size_t(r * E + o)] * w.in_proj_weight[(w0 + o) * E + i];
        dinput[r * E + i] += acc;
      }
  };
  back_project(dq, s.q_rows(), 0, dquery);
  back_project(dk, s.kv_rows(), E, dkey);
  back_project(dv, s.kv_rows(), 2 * E, dvalue);
}

}  // namespace stacom
