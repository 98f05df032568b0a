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
// fewest padded multiply-adds on the two products of one (batch, head) as attention_pair computes them,
// logitsᵀ = k·qᵀ (S × L, over D) and ctx = P·v (L × D, over S) in NR-query blocks. Every micro-kernel
// of one ISA sums each element over k in the same order with the same operations, so the choice
// changes the speed, never the bits.
const gemm_detail::GemmKernel& attention_kernel(int64_t L, int64_t S, int64_t D) {
  const std::span<const gemm_detail::GemmKernel> variants = gemm_detail::gemm_kernel_variants_for(active_isa());
  const gemm_detail::GemmKernel* best = &variants[0];
  double best_cost = -1;
  for (const gemm_detail::GemmKernel& k : variants) {
    const double queries = double(round_up(L, k.nr));
    const double cost = queries * double(round_up(S, k.mr) * D + S * round_up(D, k.nr));
    if (best_cost < 0 || cost < best_cost) {
      best_cost = cost;
      best = &k;
    }
  }
  return *best;
}

// Where attention_pair keeps its operands (floats, in the per-thread scratch; every part starts on a
// cache line). The keys are the A operand of the logits (MR-key panels over D), the values the B
// operand of P·v (NR-column panels over S); one NR-query block at a time has its qᵀ panel, its logitsᵀ
// (S_rows × NR: row j holds key j's logits for the block's queries, then their exps) and per query
// 1/Σ and the zero key's exp.
struct CoreScratch {
  int64_t KD = 0, KS = 0;  // k-blocks over D (logits) and over S (P·v), as the GEMM driver makes them
  int64_t S_rows = 0, D_pad = 0;
  int64_t kp = 0, vp = 0, qp = 0, lt = 0, inv = 0, zero_e = 0, floats = 0;  // offsets, then the total

  CoreScratch(const gemm_detail::GemmKernel& kern, const MhaShape& s) {
    const int64_t S = s.kv_len, D = s.head_dim(), MR = kern.mr, NR = kern.nr;
    KD = gemm_detail::k_block_length(D, kern.kc);
    KS = gemm_detail::k_block_length(S, kern.kc);
    S_rows = round_up(S, MR);
    D_pad = round_up(D, NR);
    const auto take = [&](int64_t n) {
      const int64_t at = floats;
      floats += round_up(n, 16);
      return at;
    };
    kp = take(S_rows * D);        // k-block dc at kp + dc·S_rows: panels (S_rows / MR, kc, MR)
    vp = take(S * D_pad);         // k-block sc at vp + sc·D_pad: panels (D_pad / NR, kc, NR)
    qp = take(D * NR);            // k-block dc at qp + dc·NR: one panel (kc, NR)
    lt = take(S_rows * NR + MR);  // (S_rows, NR); MR more: P·v's last row block may read past it
    inv = take(NR);
    zero_e = take(NR);
  }
};

// Packs one (batch, head)'s keys (A panels) and values (B panels) into the scratch.
void pack_keys_values(const gemm_detail::GemmKernel& kern, const MhaShape& s, const CoreScratch& cs, const float* k,
                      int64_t ldk, const float* v, int64_t ldv, float* work) {
  const int64_t S = s.kv_len, D = s.head_dim();
  for (int64_t dc = 0; dc < D; dc += cs.KD)
    kern.pack_a(Trans::No, k, ldk, 0, dc, S, std::min(cs.KD, D - dc), work + cs.kp + dc * cs.S_rows);
  for (int64_t sc = 0; sc < S; sc += cs.KS)
    kern.pack_b(Trans::No, v, ldv, sc, 0, std::min(cs.KS, S - sc), D, work + cs.vp + sc * cs.D_pad);
}

// The attention core of one (batch, head) pair on its packed keys and values, fused so that nothing is
// packed twice and a query block's probabilities stay in L1. Per block of NR queries: qᵀ packed as one
// B panel; logitsᵀ (S × NR) = (k·qᵀ)/√D by the micro-kernel on the key panels; masked keys' rows set to
// −inf; the softmax runs down the columns (softmax_columns_f32: e = exp(logit − max), the zero key
// included, 1/Σ per query), unnormalised; ctx = e·v by the strided-A micro-kernel reading e straight
// from logitsᵀ (its rows are the A panel's k steps: no packing of P); then each ctx row is scaled by its
// 1/Σ. probs (L, Sz), when kept for the backward, gets e·(1/Σ) (and the zero key's), written from the
// same e: the context does not depend on whether probs are kept. k-blocks as the GEMM driver makes
// them (over D for the logits, over S for P·v; the first with beta 0, the rest adding on).
void attend_packed(const gemm_detail::GemmKernel& kern, const MhaShape& s, const CoreScratch& cs, const float* q,
                   int64_t ldq, const uint8_t* mask, float* probs, float* ctx, int64_t ldctx, float* work) {
  const int64_t L = s.q_len, S = s.kv_len, Sz = s.key_count(), D = s.head_dim();
  const int64_t MR = kern.mr, NR = kern.nr;
  const float* kp = work + cs.kp;
  const float* vp = work + cs.vp;
  float* qp = work + cs.qp;
  float* lt = work + cs.lt;
  float* inv = work + cs.inv;
  float* zero_e = work + cs.zero_e;
  const float scale = 1.f / std::sqrt(float(D));
  for (int64_t i0 = 0; i0 < L; i0 += NR) {
    const int64_t nq = std::min(NR, L - i0);
    // lt[:S, :nq] = k·q_blockᵀ/√D
    for (int64_t dc = 0; dc < D; dc += cs.KD) {
      const int64_t kc = std::min(cs.KD, D - dc);
      kern.pack_b(Trans::Yes, q + i0 * ldq, ldq, dc, 0, kc, nq, qp + dc * NR);
      for (int64_t j = 0; j < S; j += MR)
        kern.micro(kc, kp + dc * cs.S_rows + j * kc, qp + dc * NR, lt + j * NR, NR, int(std::min(MR, S - j)), int(nq),
                   scale, dc == 0 ? 0.f : 1.f, nullptr, nullptr);
    }
    if (mask)
      for (int64_t j = 0; j < S; ++j)
        if (mask[j])
          for (int64_t c = 0; c < NR; ++c) lt[j * NR + c] = -std::numeric_limits<float>::infinity();
    softmax_columns_f32(lt, NR, S, nq, s.add_zero_attn, inv, zero_e);
    // ctx_block = e·v (the zero value adds nothing), MR queries at a time, then rows scaled by 1/Σ.
    for (int64_t r0 = 0; r0 < nq; r0 += MR) {
      const int m = int(std::min(MR, nq - r0));
      float* c = ctx + (i0 + r0) * ldctx;
      for (int64_t sc = 0; sc < S; sc += cs.KS) {
        const int64_t kc = std::min(cs.KS, S - sc);
        for (int64_t j = 0; j < D; j += NR)
          kern.micro_strided_a(kc, lt + sc * NR + r0, NR, vp + sc * cs.D_pad + j * kc, c + j, ldctx, m,
                               int(std::min(NR, D - j)), 1.f, sc == 0 ? 0.f : 1.f);
      }
    }
    for (int64_t i = 0; i < nq; ++i) {
      float* c = ctx + (i0 + i) * ldctx;
      const float r = inv[i];
      for (int64_t e = 0; e < D; ++e) c[e] *= r;
    }
    if (probs)
      for (int64_t i = 0; i < nq; ++i) {
        float* p = probs + (i0 + i) * Sz;  // p: (Sz)
        const float r = inv[i];
        for (int64_t j = 0; j < S; ++j) p[j] = lt[j * NR + i] * r;
        if (s.add_zero_attn) p[S] = zero_e[i] * r;
      }
  }
}

// The per-head slices of the views for the pair bh = b·H + h.
struct PairSlices {
  const float* q;
  const float* k;
  const float* v;
  const uint8_t* mask;
  float* probs;
  float* ctx;
};

PairSlices pair_slices(const MhaShape& s, SeqView q, SeqView k, SeqView v, const uint8_t* key_padding_mask,
                       float* probs, SeqView ctx, int64_t bh) {
  const int64_t H = s.num_heads, D = s.head_dim(), b = bh / H, h = bh % H;
  return {q.at(b, 0) + h * D,
          k.at(b, 0) + h * D,
          v.at(b, 0) + h * D,
          key_padding_mask ? key_padding_mask + b * s.kv_len : nullptr,
          probs ? probs + bh * s.q_len * s.key_count() : nullptr,
          ctx.at(b, 0) + h * D};
}

// The core of pair bh, its keys and values packed first.
void attention_pair(const gemm_detail::GemmKernel& kern, const MhaShape& s, const CoreScratch& cs, SeqView q, SeqView k,
                    SeqView v, const uint8_t* key_padding_mask, float* probs, SeqView ctx, int64_t bh, float* scratch) {
  const PairSlices p = pair_slices(s, q, k, v, key_padding_mask, probs, ctx, bh);
  pack_keys_values(kern, s, cs, p.k, k.row_stride, p.v, v.row_stride, scratch);
  attend_packed(kern, s, cs, p.q, q.row_stride, p.mask, p.probs, p.ctx, ctx.row_stride, scratch);
}

}  // namespace

int64_t attention_core_scratch_floats(const MhaShape& s) {
  s.validate("attention_core_scratch_floats");
  return CoreScratch(attention_kernel(s.q_len, s.kv_len, s.head_dim()), s).floats;
}

void attention_core_serial_f32(const MhaShape& s, SeqView q, SeqView k, SeqView v, const uint8_t* key_padding_mask,
                               float* probs, SeqView ctx, int64_t b0, int64_t b1, float* scratch) {
  s.validate("attention_core_serial_f32");
  if (b0 < 0 || b1 > s.batch || b0 > b1)
    throw std::invalid_argument("attention_core_serial_f32: batch range [" + std::to_string(b0) + ", " +
                                std::to_string(b1) + ") outside [0, " + std::to_string(s.batch) + ")");
  const int64_t H = s.num_heads;
  const gemm_detail::GemmKernel& kern = attention_kernel(s.q_len, s.kv_len, s.head_dim());
  const CoreScratch cs(kern, s);
  if (k.batch_stride == 0 && v.batch_stride == 0) {
    // Every batch item reads the same keys and values (the object tokens' K/V): each head's are packed
    // once for all of them. The same packed operands as per pair, so the same bits.
    for (int64_t h = 0; h < H; ++h)
      for (int64_t b = b0; b < b1; ++b) {
        const PairSlices p = pair_slices(s, q, k, v, key_padding_mask, probs, ctx, b * H + h);
        if (b == b0) pack_keys_values(kern, s, cs, p.k, k.row_stride, p.v, v.row_stride, scratch);
        attend_packed(kern, s, cs, p.q, q.row_stride, p.mask, p.probs, p.ctx, ctx.row_stride, scratch);
      }
    return;
  }
  for (int64_t bh = b0 * H; bh < b1 * H; ++bh)
    attention_pair(kern, s, cs, q, k, v, key_padding_mask, probs, ctx, bh, scratch);
}

void attention_core_forward_f32(const MhaShape& s, SeqView q, SeqView k, SeqView v, const uint8_t* key_padding_mask,
                                float* probs, SeqView ctx, Arena& arena) {
  const int64_t per_thread = attention_core_scratch_floats(s);
  const int threads = omp_in_parallel() ? 1 : omp_get_max_threads();
  float* work = static_cast<float*>(arena.alloc_bytes(size_t(threads * per_thread) * sizeof(float)));
  const gemm_detail::GemmKernel& kern = attention_kernel(s.q_len, s.kv_len, s.head_dim());
  const CoreScratch cs(kern, s);
  const int64_t pairs = s.batch * s.num_heads;
  // One (b, h) pair per iteration: each pair is computed by one thread, whatever the thread count.
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int64_t bh = 0; bh < pairs; ++bh)
    attention_pair(kern, s, cs, q, k, v, key_padding_mask, probs, ctx, bh,
                   work + int64_t(omp_get_thread_num()) * per_thread);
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

void mha_backward_f32(const MhaShape& s, const MhaWeights& w, MhaInputs inputs, const MhaSaved& saved, const float* dy,
                      float* dquery, float* dkey, float* dvalue, Arena& arena) {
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
    float* ds = dlogits + bh * L * Sz;           // (L, Sz); only [:, :S] is used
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
      gemm_f32(Trans::Yes, Trans::No, S, D, L, 1.f, ds, Sz, q.at(b, 0) + h * D, q.row_stride, 0.f, dk.at(b, 0) + h * D,
               dk.row_stride);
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

MhaShape mha_shape_for(const MhaParams& p, const Shape& query, const Shape& key, const Shape& value, const char* who) {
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
  if (query[2] != s.embed_dim)
    fail("query: last dimension " + std::to_string(query[2]) + " != E " + std::to_string(s.embed_dim));
  if (key[2] != s.embed_dim)
    fail("key: last dimension " + std::to_string(key[2]) + " != E " + std::to_string(s.embed_dim));
  if (key_batch != s.batch)
    fail("key: batch " + std::to_string(key_batch) + " != query batch " + std::to_string(s.batch));
  if (!p.in_proj_bias.empty() && p.in_proj_bias.shape() != Shape{3 * s.embed_dim})
    fail("in_proj_bias: expected (" + std::to_string(3 * s.embed_dim) + "), got " + p.in_proj_bias.shape().str());
  if (p.out_proj_weight.shape() != Shape{s.embed_dim, s.embed_dim})
    fail("out_proj_weight: expected (E, E) with E " + std::to_string(s.embed_dim) + ", got " +
         p.out_proj_weight.shape().str());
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
                           : same_tensor(key, value)                          ? MhaInputs::SharedKeyValue
                                                                              : MhaInputs::Distinct;
  const Tensor qc = query.contiguous(), kc = key.contiguous(), vc = value.contiguous();
  if (y.empty()) y = arena.alloc(query.shape());
  if (y.shape() != query.shape() || !y.is_contiguous())
    throw std::invalid_argument(std::string(who) + ": y: expected a contiguous " + query.shape().str() + ", got " +
                                y.shape().str());
  mha_forward_f32(s, w, inputs, qc.data(), kc.data(), vc.data(), key_padding_mask, y.data(), arena, nullptr);
}

}  // namespace stacom
