// kernels/ops/attention.cpp — multi-head attention forward/backward (see attention.h): projections
// as whole-activation GEMMs, then per (batch, head) the attention core on strided head slices.
#include "kernels/ops/attention.h"

#include <omp.h>

#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>

#include "kernels/cpu.h"
#include "kernels/gemm.h"
#include "kernels/gemm/gemm_internal.h"
#include "kernels/ops/softmax.h"

namespace stacom {

void MhaShape::validate(const char* who) const {
  auto fail = [&](const std::string& what) { throw std::invalid_argument(std::string(who) + ": " + what); };
  if (batch <= 0 || q_len <= 0 || kv_len <= 0) fail("batch, query and key lengths must be positive");
  if (embed_dim <= 0 || num_heads <= 0) fail("embed_dim and num_heads must be positive");
  if (embed_dim % num_heads != 0)
    fail("embed_dim " + std::to_string(embed_dim) + " is not divisible by num_heads " + std::to_string(num_heads));
}

namespace {

// The view of a (B, len, ·) activation stored in torch's layout with `ld` floats per row.
SeqView seq_view(const MhaShape& s, float* data, int64_t len, int64_t ld) {
  return s.batch_first ? SeqView{data, len * ld, ld} : SeqView{data, ld, s.batch * ld};
}

// out (rows, n) = in (rows, E)·W[w0 : w0 + n]ᵀ + bias[w0 : w0 + n], W (·, E) row-major.
void project(const float* in, int64_t rows, int64_t E, const float* W, const float* bias, int64_t w0, int64_t n,
             float* out) {
  gemm_f32(Trans::No, Trans::Yes, rows, n, E, 1.f, in, E, W + w0 * E, E, 0.f, out, n);
  if (!bias) return;
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t o = 0; o < n; ++o) out[r * n + o] += bias[w0 + o];
}

void check_inputs(const MhaShape& s, const MhaWeights& w, MhaInputs inputs, const uint8_t* key_padding_mask,
                  const char* who) {
  s.validate(who);
  if (!w.in_proj_weight || !w.out_proj_weight)
    throw std::invalid_argument(std::string(who) + ": in_proj_weight and out_proj_weight are required");
  if (inputs == MhaInputs::SelfAttention && s.q_len != s.kv_len)
    throw std::invalid_argument(std::string(who) + ": self-attention needs q_len == kv_len, got " +
                                std::to_string(s.q_len) + " and " + std::to_string(s.kv_len));
  if (key_padding_mask && !s.add_zero_attn)
    for (int64_t b = 0; b < s.batch; ++b) {
      bool any_visible = false;
      for (int64_t j = 0; j < s.kv_len; ++j) any_visible = any_visible || key_padding_mask[b * s.kv_len + j] == 0;
      if (!any_visible)
        throw std::invalid_argument(std::string(who) + ": key_padding_mask masks every key of batch item " +
                                    std::to_string(b) + " (no softmax is defined; torch returns NaN)");
    }
}

}  // namespace

namespace {

int64_t round_up(int64_t n, int64_t m) { return (n + m - 1) / m * m; }

// The GEMM tile used by the fused core: among the active ISA's micro-kernels, the one that wastes the
// fewest padded multiply-adds on the two products of one (batch, head), q·kᵀ (L × S × D) and P·v
// (L × D × S). Every micro-kernel of one ISA sums each element over k in the same order with the same
// operations, so the choice changes the speed, never the bits.
const gemm_detail::GemmKernel& attention_kernel(int64_t L, int64_t S, int64_t D) {
  const std::span<const gemm_detail::GemmKernel> variants = gemm_detail::gemm_kernel_variants_for(active_isa());
  const gemm_detail::GemmKernel* best = &variants[0];
  double best_cost = -1;
  for (const gemm_detail::GemmKernel& k : variants) {
    const double cost = double(round_up(L, k.mr)) * double(round_up(S, k.nr) * D + round_up(D, k.nr) * S);
    if (best_cost < 0 || cost < best_cost) {
      best_cost = cost;
      best = &k;
    }
  }
  return *best;
}

// The attention core of one (batch, head) pair, fused so that no operand is packed twice and the
// probabilities of a query block stay in L1: kᵀ and v are packed once into the micro-kernel's B
// panels; then for every MR-row block of queries the logits (MR, Sz) are computed straight from the
// packed panels, softmaxed in place, packed (as P·v's A operand) by the kernel's own packing routine,
// and multiplied into ctx. k-blocks as the GEMM driver makes them (over D for the logits, over S for
// P·v; the first with beta 0, the rest adding on). probs (L, Sz) keeps the probabilities for the
// backward (the logits are computed in it), or nullptr: then one MR-row block of scratch is reused.
// The same code with and without probs, so both give the same bits.
// Scratch layout (floats) in `work`: kp (D·S_pad), vp (S·D_pad), qp (MR·KD), logits (MR·Sz), pp (MR·KS).
void attention_pair_fused(const gemm_detail::GemmKernel& kern, const MhaShape& s, const float* q, int64_t ldq,
                          const float* k, int64_t ldk, const float* v, int64_t ldv, const uint8_t* mask, float* probs,
                          float* ctx, int64_t ldctx, float* work) {
  const int64_t L = s.q_len, S = s.kv_len, Sz = s.key_count(), D = s.head_dim();
  const int64_t MR = kern.mr, NR = kern.nr;
  const int64_t S_pad = round_up(S, NR), D_pad = round_up(D, NR);
  const int64_t KD = gemm_detail::k_block_length(D, kern.kc), KS = gemm_detail::k_block_length(S, kern.kc);
  float* kp = work;                // kp: op(B) = kᵀ (D × S) in k-blocks over D, block dc at dc·S_pad
  float* vp = kp + D * S_pad;      // vp: op(B) = v (S × D) in k-blocks over S, block sc at sc·D_pad
  float* qp = vp + S * D_pad;      // qp: one packed MR-row query block, (KD, MR)
  float* scratch_logits = qp + MR * KD;  // (MR, Sz) when probs is not kept
  float* pp = scratch_logits + MR * Sz;  // pp: one packed MR-row block of P, (KS, MR)
  const float scale = 1.f / std::sqrt(float(D));
  for (int64_t dc = 0; dc < D; dc += KD)
    kern.pack_b(Trans::Yes, k, ldk, dc, 0, std::min(KD, D - dc), S, kp + dc * S_pad);
  for (int64_t sc = 0; sc < S; sc += KS)
    kern.pack_b(Trans::No, v, ldv, sc, 0, std::min(KS, S - sc), D, vp + sc * D_pad);

  for (int64_t i0 = 0; i0 < L; i0 += MR) {
    const int m = int(std::min(MR, L - i0));
    float* logits = probs ? probs + i0 * Sz : scratch_logits;  // logits: (m, Sz)
    // logits[:, :S] = (q_block·kᵀ)/√D
    for (int64_t dc = 0; dc < D; dc += KD) {
      const int64_t kc = std::min(KD, D - dc);
      kern.pack_a(Trans::No, q, ldq, i0, dc, m, kc, qp);
      for (int64_t j = 0; j < S; j += NR)
        kern.micro(kc, qp, kp + dc * S_pad + j * kc, logits + j, Sz, m, int(std::min(NR, S - j)), scale,
                   dc == 0 ? 0.f : 1.f, nullptr, nullptr);
    }
    for (int i = 0; i < m; ++i) {
      float* row = logits + i * Sz;
      if (s.add_zero_attn) row[S] = 0.f;  // q·(zero key) = 0
      if (mask)
        for (int64_t j = 0; j < S; ++j)
          if (mask[j]) row[j] = -std::numeric_limits<float>::infinity();
    }
    softmax_rows_f32(logits, Sz, m, Sz, logits, Sz);
    // ctx_block = P[:, :S]·v (the zero value adds nothing)
    float* c = ctx + i0 * ldctx;
    for (int64_t sc = 0; sc < S; sc += KS) {
      const int64_t kc = std::min(KS, S - sc);
      kern.pack_a(Trans::No, logits, Sz, 0, sc, m, kc, pp);
      for (int64_t j = 0; j < D; j += NR)
        kern.micro(kc, pp, vp + sc * D_pad + j * kc, c + j, ldctx, m, int(std::min(NR, D - j)), 1.f,
                   sc == 0 ? 0.f : 1.f, nullptr, nullptr);
    }
  }
}

// attention_pair_fused on the pair bh = b·H + h of the views.
void attention_pair(const gemm_detail::GemmKernel& kern, const MhaShape& s, SeqView q, SeqView k, SeqView v,
                    const uint8_t* key_padding_mask, float* probs, SeqView ctx, int64_t bh, float* scratch) {
  const int64_t H = s.num_heads, D = s.head_dim(), b = bh / H, h = bh % H;
  attention_pair_fused(kern, s, q.at(b, 0) + h * D, q.row_stride, k.at(b, 0) + h * D, k.row_stride, v.at(b, 0) + h * D,
                       v.row_stride, key_padding_mask ? key_padding_mask + b * s.kv_len : nullptr,
                       probs ? probs + bh * s.q_len * s.key_count() : nullptr, ctx.at(b, 0) + h * D, ctx.row_stride,
                       scratch);
}

}  // namespace

int64_t attention_core_scratch_floats(const MhaShape& s) {
  s.validate("attention_core_scratch_floats");
  const int64_t D = s.head_dim(), L = s.q_len, S = s.kv_len, Sz = s.key_count();
  const gemm_detail::GemmKernel& kern = attention_kernel(L, S, D);
  const int64_t MR = kern.mr, NR = kern.nr;
  const int64_t KD = gemm_detail::k_block_length(D, kern.kc), KS = gemm_detail::k_block_length(S, kern.kc);
  // attention_pair_fused's buffers, rounded to whole cache lines so that slots stay 64-byte aligned.
  return round_up(D * round_up(S, NR) + S * round_up(D, NR) + MR * KD + MR * Sz + MR * KS, 16);
}

void attention_core_serial_f32(const MhaShape& s, SeqView q, SeqView k, SeqView v, const uint8_t* key_padding_mask,
                               float* probs, SeqView ctx, int64_t b0, int64_t b1, float* scratch) {
  s.validate("attention_core_serial_f32");
  if (b0 < 0 || b1 > s.batch || b0 > b1)
    throw std::invalid_argument("attention_core_serial_f32: batch range [" + std::to_string(b0) + ", " +
                                std::to_string(b1) + ") outside [0, " + std::to_string(s.batch) + ")");
  const int64_t H = s.num_heads;
  const gemm_detail::GemmKernel& kern = attention_kernel(s.q_len, s.kv_len, s.head_dim());
  for (int64_t bh = b0 * H; bh < b1 * H; ++bh)
    attention_pair(kern, s, q, k, v, key_padding_mask, probs, ctx, bh, scratch);
}

void attention_core_forward_f32(const MhaShape& s, SeqView q, SeqView k, SeqView v, const uint8_t* key_padding_mask,
                                float* probs, SeqView ctx, Arena& arena) {
  const int64_t per_thread = attention_core_scratch_floats(s);
  const int threads = omp_in_parallel() ? 1 : omp_get_max_threads();
  float* work = static_cast<float*>(arena.alloc_bytes(size_t(threads * per_thread) * sizeof(float)));
  const gemm_detail::GemmKernel& kern = attention_kernel(s.q_len, s.kv_len, s.head_dim());
  const int64_t pairs = s.batch * s.num_heads;
  // One (b, h) pair per iteration: each pair is computed by one thread, whatever the thread count.
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int64_t bh = 0; bh < pairs; ++bh)
    attention_pair(kern, s, q, k, v, key_padding_mask, probs, ctx, bh, work + int64_t(omp_get_thread_num()) * per_thread);
}

void mha_forward_f32(const MhaShape& s, const MhaWeights& w, MhaInputs inputs, const float* query, const float* key,
                     const float* value, const uint8_t* key_padding_mask, float* y, Arena& arena, MhaSaved* saved) {
  check_inputs(s, w, inputs, key_padding_mask, "mha_forward_f32");
  const int64_t E = s.embed_dim, L = s.q_len, S = s.kv_len;
  // In-projection, fused where inputs are one tensor.
  SeqView q, k, v;
  if (inputs == MhaInputs::SelfAttention) {
    // qkv: (B·L, 3E)
    float* qkv = arena.alloc({s.q_rows(), 3 * E}).data();
    project(query, s.q_rows(), E, w.in_proj_weight, w.in_proj_bias, 0, 3 * E, qkv);
    q = seq_view(s, qkv, L, 3 * E);
    k = seq_view(s, qkv + E, S, 3 * E);
    v = seq_view(s, qkv + 2 * E, S, 3 * E);
  } else {
    // qp: (B·L, E)
    float* qp = arena.alloc({s.q_rows(), E}).data();
    project(query, s.q_rows(), E, w.in_proj_weight, w.in_proj_bias, 0, E, qp);
    q = seq_view(s, qp, L, E);
    if (inputs == MhaInputs::SharedKeyValue) {
      // kv: (B·S, 2E)
      float* kv = arena.alloc({s.kv_rows(), 2 * E}).data();
      project(key, s.kv_rows(), E, w.in_proj_weight, w.in_proj_bias, E, 2 * E, kv);
      k = seq_view(s, kv, S, 2 * E);
      v = seq_view(s, kv + E, S, 2 * E);
    } else {
      // kp, vp: (B·S, E)
      float* kp = arena.alloc({s.kv_rows(), E}).data();
      float* vp = arena.alloc({s.kv_rows(), E}).data();
      project(key, s.kv_rows(), E, w.in_proj_weight, w.in_proj_bias, E, E, kp);
      project(value, s.kv_rows(), E, w.in_proj_weight, w.in_proj_bias, 2 * E, E, vp);
      k = seq_view(s, kp, S, E);
      v = seq_view(s, vp, S, E);
    }
  }
  // probs: (B, H, L, Sz) when saved
  float* probs = saved ? arena.alloc({s.batch, s.num_heads, L, s.key_count()}).data() : nullptr;
  // ctx: (B·L, E) in the query's layout, so that the out-projection is one GEMM giving y's layout.
  float* ctx = arena.alloc({s.q_rows(), E}).data();
  attention_core_forward_f32(s, q, k, v, key_padding_mask, probs, seq_view(s, ctx, L, E), arena);
  project(ctx, s.q_rows(), E, w.out_proj_weight, w.out_proj_bias, 0, E, y);
  if (saved) *saved = MhaSaved{q, k, v, probs};
}

void mha_backward_f32(const MhaShape& s, const MhaWeights& w, MhaInputs inputs, const MhaSaved& saved,
                      const float* dy, float* dquery, float* dkey, float* dvalue, Arena& arena) {
  check_inputs(s, w, inputs, nullptr, "mha_backward_f32");
  if (!saved.probs) throw std::invalid_argument("mha_backward_f32: the forward kept no probabilities");
  // Which projected gradients are needed: key/value ones only when an input gradient wants them
  // (cross-attention on constant object tokens needs the query's alone).
  const bool need_q = dquery != nullptr;
  const bool need_kv = inputs == MhaInputs::SelfAttention    ? need_q
                       : inputs == MhaInputs::SharedKeyValue ? dkey != nullptr
                                                             : (dkey != nullptr || dvalue != nullptr);
  if (!need_q && !need_kv) return;
  const int64_t E = s.embed_dim, H = s.num_heads, D = s.head_dim(), L = s.q_len, S = s.kv_len, Sz = s.key_count();
  const float scale = 1.f / std::sqrt(float(D));
  // y = ctx·W_outᵀ + b_out  →  dctx = dy·W_out.  dctx: (B·L, E) in the query's layout.
  float* dctx_data = arena.alloc({s.q_rows(), E}).data();
  gemm_f32(Trans::No, Trans::No, s.q_rows(), E, E, 1.f, dy, E, w.out_proj_weight, E, 0.f, dctx_data, E);
  const SeqView dctx = seq_view(s, dctx_data, L, E);
  // Gradients of the projected q, k, v, laid out like the forward's (fused) projections so that the
  // input gradients are again one GEMM per input tensor.
  SeqView dq, dk, dv;
  float *dq_data = nullptr, *dkv_data = nullptr, *dk_data = nullptr, *dv_data = nullptr;
  if (inputs == MhaInputs::SelfAttention) {
    dq_data = arena.alloc({s.q_rows(), 3 * E}).data();  // dqkv: (B·L, 3E)
    dq = seq_view(s, dq_data, L, 3 * E);
    dk = seq_view(s, dq_data + E, S, 3 * E);
    dv = seq_view(s, dq_data + 2 * E, S, 3 * E);
  } else {
    dq_data = arena.alloc({s.q_rows(), E}).data();  // dq: (B·L, E)
    dq = seq_view(s, dq_data, L, E);
    if (inputs == MhaInputs::SharedKeyValue) {
      dkv_data = arena.alloc({s.kv_rows(), 2 * E}).data();  // dkv: (B·S, 2E)
      dk = seq_view(s, dkv_data, S, 2 * E);
      dv = seq_view(s, dkv_data + E, S, 2 * E);
    } else {
      dk_data = arena.alloc({s.kv_rows(), E}).data();  // dk, dv: (B·S, E)
      dv_data = arena.alloc({s.kv_rows(), E}).data();
      dk = seq_view(s, dk_data, S, E);
      dv = seq_view(s, dv_data, S, E);
    }
  }
  // dlogits: (B, H, L, Sz), one block per (b, h).
  float* dlogits = arena.alloc({s.batch, H, L, Sz}).data();
  const SeqView q = saved.q, k = saved.k, v = saved.v;
  const int64_t pairs = s.batch * H;
#pragma omp parallel for schedule(static)
  for (int64_t bh = 0; bh < pairs; ++bh) {
    const int64_t b = bh / H, h = bh % H;
    const float* p = saved.probs + bh * L * Sz;  // (L, Sz)
    float* ds = dlogits + bh * L * Sz;          // (L, Sz); only [:, :S] is used
    const float* dctx_bh = dctx.at(b, 0) + h * D;
    // ctx = P·v  →  dP = dctx·vᵀ,  dv = Pᵀ·dctx   (the zero value's column of dP is 0)
    gemm_f32(Trans::No, Trans::Yes, L, S, D, 1.f, dctx_bh, dctx.row_stride, v.at(b, 0) + h * D, v.row_stride, 0.f, ds,
             Sz);
    if (need_kv)
      gemm_f32(Trans::Yes, Trans::No, S, D, L, 1.f, p, Sz, dctx_bh, dctx.row_stride, 0.f, dv.at(b, 0) + h * D,
               dv.row_stride);
    // P = softmax(logits)  →  dlogits = P ⊙ (dP − Σ_j P·dP), times 1/√D for logits = (q·kᵀ)/√D.
    // (The zero key's dP is 0, so the sum runs over the S real keys.) Eight lanes, folded in a fixed order.
    for (int64_t i = 0; i < L; ++i) {
      const float* pi = p + i * Sz;
      float* di = ds + i * Sz;
      float lane[8] = {};
      int64_t j = 0;
      for (; j + 8 <= S; j += 8)
        for (int l = 0; l < 8; ++l) lane[l] += pi[j + l] * di[j + l];
      float dot = ((lane[0] + lane[4]) + (lane[1] + lane[5])) + ((lane[2] + lane[6]) + (lane[3] + lane[7]));
      for (; j < S; ++j) dot += pi[j] * di[j];
      for (j = 0; j < S; ++j) di[j] = scale * (pi[j] * (di[j] - dot));
    }
    // logits = (q·kᵀ)/√D  →  dq = dlogits·k,  dk = dlogitsᵀ·q   (the zero key is a constant)
    if (need_q)
      gemm_f32(Trans::No, Trans::No, L, D, S, 1.f, ds, Sz, k.at(b, 0) + h * D, k.row_stride, 0.f, dq.at(b, 0) + h * D,
               dq.row_stride);
    if (need_kv)
      gemm_f32(Trans::Yes, Trans::No, S, D, L, 1.f, ds, Sz, q.at(b, 0) + h * D, q.row_stride, 0.f,
               dk.at(b, 0) + h * D, dk.row_stride);
  }
  // q = query·W_qᵀ + b_q etc.  →  dquery += dq·W_q (biases do not reach the inputs).
  const float* W = w.in_proj_weight;
  if (inputs == MhaInputs::SelfAttention) {
    if (dquery) gemm_f32(Trans::No, Trans::No, s.q_rows(), E, 3 * E, 1.f, dq_data, 3 * E, W, E, 1.f, dquery, E);
    return;
  }
  if (dquery) gemm_f32(Trans::No, Trans::No, s.q_rows(), E, E, 1.f, dq_data, E, W, E, 1.f, dquery, E);
  if (inputs == MhaInputs::SharedKeyValue) {
    if (dkey) gemm_f32(Trans::No, Trans::No, s.kv_rows(), E, 2 * E, 1.f, dkv_data, 2 * E, W + E * E, E, 1.f, dkey, E);
    return;
  }
  if (dkey) gemm_f32(Trans::No, Trans::No, s.kv_rows(), E, E, 1.f, dk_data, E, W + E * E, E, 1.f, dkey, E);
  if (dvalue) gemm_f32(Trans::No, Trans::No, s.kv_rows(), E, E, 1.f, dv_data, E, W + 2 * E * E, E, 1.f, dvalue, E);
}

namespace {

bool same_tensor(const Tensor& a, const Tensor& b) { return a.data() == b.data() && a.shape() == b.shape(); }

}  // namespace

MhaShape mha_shape_for(const MhaParams& p, const Shape& query, const Shape& key, const Shape& value,
                       const char* who) {
  auto fail = [&](const std::string& what) { throw std::invalid_argument(std::string(who) + ": " + what); };
  if (query.nd != 3) fail("query: expected 3-D (B, L, E) or (L, B, E), got " + query.str());
  if (key.nd != 3) fail("key: expected 3-D, got " + key.str());
  if (value != key) fail("value: shape " + value.str() + " differs from key " + key.str());
  const Shape& w = p.in_proj_weight.shape();
  if (w.nd != 2 || w[0] != 3 * w[1]) fail("in_proj_weight: expected (3E, E), got " + w.str());
  MhaShape s;
  s.embed_dim = w[1];
  s.num_heads = p.num_heads;
  s.batch_first = p.batch_first;
  s.add_zero_attn = p.add_zero_attn;
  s.batch = p.batch_first ? query[0] : query[1];
  s.q_len = p.batch_first ? query[1] : query[0];
  s.kv_len = p.batch_first ? key[1] : key[0];
  const int64_t key_batch = p.batch_first ? key[0] : key[1];
  if (query[2] != s.embed_dim) fail("query: last dimension " + std::to_string(query[2]) + " != E " + std::to_string(s.embed_dim));
  if (key[2] != s.embed_dim) fail("key: last dimension " + std::to_string(key[2]) + " != E " + std::to_string(s.embed_dim));
  if (key_batch != s.batch) fail("key: batch " + std::to_string(key_batch) + " != query batch " + std::to_string(s.batch));
  if (!p.in_proj_bias.empty() && p.in_proj_bias.shape() != Shape{3 * s.embed_dim})
    fail("in_proj_bias: expected (" + std::to_string(3 * s.embed_dim) + "), got " + p.in_proj_bias.shape().str());
  if (p.out_proj_weight.shape() != Shape{s.embed_dim, s.embed_dim})
    fail("out_proj_weight: expected (E, E) with E " + std::to_string(s.embed_dim) + ", got " + p.out_proj_weight.shape().str());
  if (!p.out_proj_bias.empty() && p.out_proj_bias.shape() != Shape{s.embed_dim})
    fail("out_proj_bias: expected (" + std::to_string(s.embed_dim) + "), got " + p.out_proj_bias.shape().str());
  s.validate(who);
  return s;
}

MhaParams mha_params_from_state_dict(const std::function<const Tensor&(const std::string&)>& tensor,
                                     const std::string& prefix, int64_t num_heads, bool add_zero_attn,
                                     bool batch_first) {
  MhaParams p;
  p.in_proj_weight = tensor(prefix + ".in_proj_weight");
  p.in_proj_bias = tensor(prefix + ".in_proj_bias");
  p.out_proj_weight = tensor(prefix + ".out_proj.weight");
  p.out_proj_bias = tensor(prefix + ".out_proj.bias");
  p.num_heads = num_heads;
  p.batch_first = batch_first;
  p.add_zero_attn = add_zero_attn;
  return p;
}

MhaWeights mha_weights_of(const MhaParams& p, const char* who) {
  for (const Tensor* t : {&p.in_proj_weight, &p.in_proj_bias, &p.out_proj_weight, &p.out_proj_bias})
    if (!t->empty() && !t->is_contiguous())
      throw std::invalid_argument(std::string(who) + ": attention weights must be contiguous");
  MhaWeights w;
  w.in_proj_weight = p.in_proj_weight.data();
  w.in_proj_bias = p.in_proj_bias.empty() ? nullptr : p.in_proj_bias.data();
  w.out_proj_weight = p.out_proj_weight.data();
  w.out_proj_bias = p.out_proj_bias.empty() ? nullptr : p.out_proj_bias.data();
  return w;
}

void mha_inference_f32(const MhaParams& p, const Tensor& query, const Tensor& key, const Tensor& value,
                       const uint8_t* key_padding_mask, Tensor& y, Arena& arena) {
  const char* who = "mha_inference_f32";
  const MhaShape s = mha_shape_for(p, query.shape(), key.shape(), value.shape(), who);
  const MhaWeights w = mha_weights_of(p, who);
  const MhaInputs inputs = same_tensor(query, key) && same_tensor(key, value) ? MhaInputs::SelfAttention
                           : same_tensor(key, value)                           ? MhaInputs::SharedKeyValue
                                                                               : MhaInputs::Distinct;
  const Tensor qc = query.contiguous(), kc = key.contiguous(), vc = value.contiguous();
  if (y.empty()) y = arena.alloc(query.shape());
  if (y.shape() != query.shape() || !y.is_contiguous())
    throw std::invalid_argument(std::string(who) + ": y: expected a contiguous " + query.shape().str() + ", got " +
                                y.shape().str());
  mha_forward_f32(s, w, inputs, qc.data(), kc.data(), vc.data(), key_padding_mask, y.data(), arena, nullptr);
}

}  // namespace stacom
