// engine/models/velocity_fused_forward.cpp — VelocityTransformer::run, the velocity network's fused
// inference forward (facts from docs/RELEASE_NETWORKS.md §1.4 and tools/reference/release_models.py
// VelocityTransformer.inference), as a queue of units that free threads take in turn.
//
// Internally the motion tokens are kept person-major, h: (S, P, T, d), so that each (sample, person)
// sequence is one contiguous attention batch item; the output is written back in the release's (S, T, P, F)
// order. Work shared per call (docs/ARCHITECTURE.md §10): the time embedding and every block's six AdaLN modulations
// (six GEMMs of width 2d per block on the T per-frame embeddings, used by both persons and all samples); the
// object tokens' OCA keys/values per block (one (T, 2d) projection, read by every sample and person through a
// zero batch stride); CA keys/values are projected once per row, from the other person's tokens written into
// the row of the person whose queries read them. The weights come packed (velocity_packing.h); bias, GELU and
// residual are fused into the GEMMs, the attention core is fused.
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/models/velocity_packing.h"
#include "engine/models/velocity_profile.h"
#include "engine/models/velocity_transformer.h"
#include "kernels/gemm.h"
#include "kernels/gemm/gemm_prepacked.h"
#include "kernels/ops/activation.h"
#include "kernels/ops/attention.h"
#include "kernels/ops/layer_norm.h"

namespace stacom::models {

namespace {

using features::kTranslBegin;

// y (rows, d) = LN(x)·(1 + scale[t]) + shift[t], the release's AdaLN (non-affine LN). Row r of x
// belongs to frame r % T (x starts at a sequence boundary). mod: (T, 2d) [1 + scale | shift] with row
// stride mod_stride (Packed folds the 1 into the modulation bias). One sweep per row, on the calling
// thread (run() is already inside its parallel region: no nested one opens).
void adaln_rows(const float* x, int64_t rows, int64_t T, int64_t d, float eps, const float* mod, int64_t mod_stride,
                float* y) {
  layer_norm_modulated_forward_f32(x, rows, d, eps, mod, mod + d, mod_stride, T, y);
}

// Progress counters that the threads of one forward publish and wait on: point-to-point waits instead
// of barriers, so a thread waits only for the work its own needs, and only until it is done. A waiting
// thread sleeps in the kernel (C++20 atomic wait: a short spin, then a futex), so that on a shared
// machine its core goes to a thread that has work, possibly the one it waits for, instead of spinning
// its time slice away.
class Progress {
 public:
  explicit Progress(int counters) : counts_(size_t(counters)) {}
  void publish(int counter, int value) {
    counts_[size_t(counter)].store(value, std::memory_order_release);
    counts_[size_t(counter)].notify_all();
  }
  // Returns once `value` or more has been published on `counter` (acquire: the writes before are visible).
  void wait_for(int counter, int value) {
    std::atomic<int>& c = counts_[size_t(counter)];
    for (int v = c.load(std::memory_order_acquire); v < value; v = c.load(std::memory_order_acquire))
      c.wait(v, std::memory_order_acquire);
  }

 private:
  std::vector<std::atomic<int>> counts_;  // value-initialised to 0
};

}  // namespace

// The fused forward, as a queue of units (a block's modulations, one sequence's embedding, one block
// of one (sample, person) sequence, one sequence's heads) that the threads take in queue order, each
// unit run start to finish by one thread alone (its GEMMs, LayerNorms and attention heads serial, no
// nested parallel regions). A thread waits (point to point, sleeping) only when the unit it took needs
// a unit still running elsewhere: for the other person's previous block, whose output the
// cross-attention reads. Whichever thread is free takes the next unit, so a thread that the machine
// deschedules holds up at most the unit it is in, rather than every thread at a barrier after each
// split GEMM or attention call.
// Bits: every unit computes the same rows in the same order whichever thread runs it (a GEMM sums each
// element over k in the same order for any tile), so the output does not depend on the thread count.
void VelocityTransformer::run(const Window& w, const Tensor& x_in, float t, Tensor& out, Arena& arena,
                              Trace* trace) const {
  const int64_t T = w.frames, d = cfg_.d_model, H = cfg_.num_heads, L = cfg_.num_layers, F = kFeatureDim;
  const int64_t ff = cfg_.ff_size;
  if (x_in.ndim() != 4 || x_in.dim(1) != T || x_in.dim(2) != kPersons || x_in.dim(3) != F || x_in.dim(0) < 1)
    throw std::invalid_argument("velocity transformer: x: expected (S, " + std::to_string(T) + ", 2, 235), got " +
                                x_in.shape().str());
  const int64_t S = x_in.dim(0), SP = S * kPersons, R = SP * T;  // R token rows, person-major (s, p, t)
  const Tensor x = x_in.contiguous();
  const Shape out_shape{S, T, kPersons, F};
  if (out.empty() || out.shape() != out_shape || !out.is_contiguous()) out = Tensor(out_shape);
  const Packed& pk = *packed_;
  StageProfile prof;

  // emb: (T, d) = time_mlp(t) + feature_embed(cond); silu_emb = SiLU(emb).
  const Tensor temb = time_embedding(t);
  float* silu_emb = arena.alloc({T, d}).data();
  for (int64_t f = 0; f < T; ++f)
    for (int64_t e = 0; e < d; ++e) silu_emb[f * d + e] = w.feature_emb.data()[f * d + e] + temb.data()[e];
  activation_forward_f32(Activation::Silu, silu_emb, T * d, silu_emb);

  // Buffers (all from the arena, reused by every call once it has grown).
  const int64_t mod_width = 2 * d;  // row stride of one AdaLN's modulations
  float* mods =
      arena.alloc({L * kAdaLnPerBlock, T, 2 * d}).data();  // mods: (L·6, T, 2d) every AdaLN's [1 + scale | shift]
  const auto modulation = [&](int64_t i, int j) { return mods + (i * kAdaLnPerBlock + j) * T * mod_width; };  // (T, 2d)
  float* obj_kv = arena.alloc({L, T, 2 * d}).data();  // obj_kv: (L, T, 2d) each block's object K | V
  float* obj_a = arena.alloc({L, T, d}).data();       // obj_a: (L, T, d) OCA xf_norm(obj_tokens)
  float* motion_in = arena.alloc({R, F + 3}).data();  // motion_in: (R, 238) = [x_p, rel_p]
  float* h = arena.alloc({R, d}).data();              // h: (R, d) block input tokens
  float* h1 = arena.alloc({R, d}).data();             // h1: (R, d) residual stream inside a block
  float* a = arena.alloc({R, d}).data();              // a: (R, d) AdaLN output (queries)
  float* kv_in = arena.alloc({R, d}).data();          // kv_in: (R, d) CA key/value input (other person)
  float* qkv = arena.alloc({R, 3 * d}).data();        // qkv: (R, 3d) projections
  float* ctx = arena.alloc({R, d}).data();            // ctx: (R, d) attention context
  float* ffh = arena.alloc({R, ff}).data();           // ffh: (R, ff)
  MhaShape shape;
  shape.batch = SP;
  shape.q_len = T;
  shape.kv_len = T;
  shape.embed_dim = d;
  shape.num_heads = H;
  shape.add_zero_attn = true;
  const int threads = int(std::min<int64_t>(omp_get_max_threads(), SP));
  const int64_t attn_floats = attention_core_scratch_floats(shape);
  float* attn_scratch = static_cast<float*>(arena.alloc_bytes(size_t(threads * attn_floats) * sizeof(float)));
  if (trace) {
    trace->rel = Tensor({S, T, kPersons, 3});
    trace->tokens = Tensor({S, T, kPersons, d});
    trace->blocks.assign(size_t(L), Tensor());
    for (Tensor& b : trace->blocks) b = Tensor({S, T, kPersons, d});
  }
  const float eps = cfg_.adaln_eps;
  const float* mean = global_mean().data();
  const float* std_ = global_std().data();
  const float* pe = p("sequence_pos_encoder.pe").data();
  // The forward as a queue of units taken in order by whichever thread is free (see the comment
  // above run()): [0, L) block i's modulations and object K/V; [L, L + SP) sequence sp's token
  // embedding; then block i of the sequences for i = 0..L−1 (one unit per sequence, or per sample:
  // seqs_per_unit below); then sequence sp's heads.
  // Every unit depends only on units before it in the queue, so a thread waiting for one always waits
  // for a unit that some thread is running (no deadlock).
  //   mods_done[i] = 1: block i's modulations and object K/V are written.
  //   stage[sp] = 1: sequence sp's embedding (block 0's input) is written; i + 2: block i's output is.
  // Block i reads its input from buffer i % 2 (h, h1) and writes its output to the other one, which
  // held block i − 1's input: the partner sequence's block i − 1 read it (its CA keys), which
  // stage[partner] ≥ i + 1, needed anyway for the partner's block i input, guarantees.
  Progress mods_done{int(L)}, stage{int(SP)};
  // A block unit covers one sequence when threads can share a block's work, both persons of a sample
  // on one thread: there each weight and each AdaLN's modulations are read for the two persons back to
  // back (two T-row GEMMs in a row) while they are in cache, instead of once per person a whole block of
  // other reads apart. The rows and their order of operations are the same, so are the bits (tests).
  const int64_t seqs_per_unit = threads == 1 ? kPersons : 1, block_units = SP / seqs_per_unit;
  const int64_t units = L + SP + L * block_units + SP;
  std::atomic<int64_t> next_unit{0};
  prof.mark("setup");

#pragma omp parallel num_threads(threads)
  {
    const int g = omp_get_thread_num();
    float* const scratch = attn_scratch + int64_t(g) * attn_floats;
    const auto mark = [&](const char* stage_name) {
      if (g == 0) prof.mark(stage_name);
    };
    // Copies sequence sp's rows of src (R, d), person-major, into dst (S, T, P, d).
    const auto to_release_layout = [&](int64_t sp, const float* src, Tensor& dst) {
      for (int64_t f = 0; f < T; ++f)
        std::memcpy(&dst.at(sp / kPersons, f, sp % kPersons, 0), src + (sp * T + f) * d, sizeof(float) * d);
    };

    // Block i's six modulations (six GEMMs on the T frame embeddings, shared by all sequences) and the
    // object tokens' OCA keys/values.
    const auto modulation_unit = [&](int64_t i) {
      const Packed::Block& pb = pk.blocks[size_t(i)];
      for (int j = 0; j < kAdaLnPerBlock; ++j)
        gemm_f32_prepacked(T, d, silu_emb, d, pb.adaln[j], 0.f, modulation(i, j), mod_width, pb.adaln_bias[j].data());
      float* oa = obj_a + i * T * d;
      adaln_rows(w.obj_tokens.data(), T, T, d, eps, modulation(i, 4), mod_width, oa);
      gemm_f32_prepacked(T, d, oa, d, pb.oca_kv, 0.f, obj_kv + i * T * 2 * d, 2 * d, pb.oca_in_bias.data() + d);
      mark("modulations");
      mods_done.publish(int(i), 1);
    };

    // Sequence sp's token embedding: rel = R_rootᵀ (obj translation − transl), de-normalised.
    const auto embedding_unit = [&](int64_t sp) {
      const int64_t s = sp / kPersons, pp = sp % kPersons;
      for (int64_t f = 0; f < T; ++f) {
        const float* xp = x.data() + ((s * T + f) * kPersons + pp) * F;  // xp: (235)
        float* row = motion_in + (sp * T + f) * (F + 3);
        std::memcpy(row, xp, sizeof(float) * F);
        float d6[6];
        for (int k = 0; k < 6; ++k) d6[k] = xp[k] * std_[k] + mean[k];
        // rotation_6d_to_matrix: rows b1, b2, b3 (F.normalize with eps 1e-12).
        float b1[3], b2[3], b3[3];
        float n1 = std::sqrt(d6[0] * d6[0] + d6[1] * d6[1] + d6[2] * d6[2]);
        n1 = std::max(n1, 1e-12f);
        for (int k = 0; k < 3; ++k) b1[k] = d6[k] / n1;
        const float dot = b1[0] * d6[3] + b1[1] * d6[4] + b1[2] * d6[5];
        float u[3];
        for (int k = 0; k < 3; ++k) u[k] = d6[3 + k] - dot * b1[k];
        float n2 = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        n2 = std::max(n2, 1e-12f);
        for (int k = 0; k < 3; ++k) b2[k] = u[k] / n2;
        b3[0] = b1[1] * b2[2] - b1[2] * b2[1];
        b3[1] = b1[2] * b2[0] - b1[0] * b2[2];
        b3[2] = b1[0] * b2[1] - b1[1] * b2[0];
        const float* m = w.obj_pose.data() + f * 16;
        float off[3];
        for (int k = 0; k < 3; ++k)
          off[k] = m[k * 4 + 3] - (xp[kTranslBegin + k] * std_[kTranslBegin + k] + mean[kTranslBegin + k]);
        // Rᵀ·off with R's rows b1, b2, b3: component k = Σ_r R[r][k]·off[r].
        for (int k = 0; k < 3; ++k) row[F + k] = b1[k] * off[0] + b2[k] * off[1] + b3[k] * off[2];
        if (trace)
          for (int k = 0; k < 3; ++k) trace->rel.at(s, f, pp, k) = row[F + k];
      }
      float* hs = h + sp * T * d;  // hs: (T, d)
      gemm_f32_prepacked(T, F + 3, motion_in + sp * T * (F + 3), F + 3, pk.motion_embed, 0.f, hs, d,
                         p("motion_embed.bias").data());
      for (int64_t f = 0; f < T; ++f)
        for (int64_t e = 0; e < d; ++e) hs[f * d + e] += pe[f * d + e];
      if (trace) to_release_layout(sp, h, trace->tokens);
      mark("embed");
      stage.publish(int(sp), 1);
    };

    // Block i of the n sequences sp0 .. sp0 + n − 1 (n·T token rows, contiguous in every row buffer; n
    // is 1, or 2 for both persons of one sample, see seqs_per_unit).
    const auto block_unit = [&](int64_t i, int64_t sp0, int64_t n) {
      const int64_t r0 = sp0 * T, M = n * T;
      mods_done.wait_for(int(i), 1);
      for (int64_t sp = sp0; sp < sp0 + n; ++sp) {
        stage.wait_for(int(sp), int(i) + 1);
        stage.wait_for(int(sp ^ 1), int(i) + 1);
      }
      const Packed::Block& pb = pk.blocks[size_t(i)];
      const auto mod = [&](int j) { return modulation(i, j); };
      float* const h_in = i % 2 == 0 ? h : h1;   // (R, d) block input
      float* const h_out = i % 2 == 0 ? h1 : h;  // (R, d) residual stream, then block output
      float *hm = h_in + r0 * d, *om = h_out + r0 * d, *am = a + r0 * d, *kvm = kv_in + r0 * d;  // (M, d)
      float *qkvm = qkv + r0 * 3 * d, *ctxm = ctx + r0 * d, *ffm = ffh + r0 * ff;
      const SeqView ctx_view{ctx, T * d, d};
      // The projections' views: q | k | v side by side in qkv (SA; CA writes its q and k|v there too).
      const SeqView q_view{qkv, T * 3 * d, 3 * d}, k_view{qkv + d, T * 3 * d, 3 * d},
          v_view{qkv + 2 * d, T * 3 * d, 3 * d};
      // A linear layer on the unit's rows: one GEMM per sequence, T rows each (the second finds the
      // weight in cache).
      const auto linear = [&](const float* A, int64_t lda, const PrepackedB& W, float beta, float* C, int64_t ldc,
                              const float* bias, GemmActivation act = GemmActivation::None) {
        for (int64_t q = 0; q < n; ++q)
          gemm_f32_prepacked(T, lda, A + q * T * lda, lda, W, beta, C + q * T * ldc, ldc, bias, act);
      };
      // --- SA: om = h + SA(AdaLN(h)).
      adaln_rows(hm, M, T, d, eps, mod(0), mod_width, am);
      mark("adaln");
      linear(am, d, pb.sa_qkv, 0.f, qkvm, 3 * d, pb.sa_in_bias.data());
      mark("sa_qkv");
      attention_core_serial_f32(shape, q_view, k_view, v_view, nullptr, nullptr, ctx_view, sp0, sp0 + n, scratch);
      mark("attention");
      std::memcpy(om, hm, sizeof(float) * size_t(M * d));
      linear(ctxm, d, pb.sa_out, 1.f, om, d, pb.sa_out_bias.data());
      mark("out_proj");
      // --- CA: om += CA(AdaLN(om), AdaLN_xf(block input of the other person of the same sample)).
      adaln_rows(om, M, T, d, eps, mod(1), mod_width, am);
      for (int64_t sp = sp0; sp < sp0 + n; ++sp)  // each sequence's keys/values: the other person's tokens
        adaln_rows(h_in + (sp ^ 1) * T * d, T, T, d, eps, mod(2), mod_width, kv_in + sp * T * d);
      mark("adaln");
      linear(am, d, pb.ca_q, 0.f, qkvm, 3 * d, pb.ca_in_bias.data());            // q: qkv[:, 0:d]
      linear(kvm, d, pb.ca_kv, 0.f, qkvm + d, 3 * d, pb.ca_in_bias.data() + d);  // k|v
      mark("ca_proj");
      attention_core_serial_f32(shape, q_view, k_view, v_view, nullptr, nullptr, ctx_view, sp0, sp0 + n, scratch);
      mark("attention");
      linear(ctxm, d, pb.ca_out, 1.f, om, d, pb.ca_out_bias.data());
      mark("out_proj");
      // --- OCA: om += OCA(AdaLN(om), AdaLN_xf(obj_tokens)), the object K/V from the modulation unit.
      adaln_rows(om, M, T, d, eps, mod(3), mod_width, am);
      mark("adaln");
      linear(am, d, pb.oca_q, 0.f, qkvm, 3 * d, pb.oca_in_bias.data());  // q: qkv[:, 0:d]
      mark("oca_proj");
      float* kv_i = obj_kv + i * T * 2 * d;  // (T, 2d), every batch item reads it (batch stride 0)
      attention_core_serial_f32(shape, q_view, SeqView{kv_i, 0, 2 * d}, SeqView{kv_i + d, 0, 2 * d}, nullptr, nullptr,
                                ctx_view, sp0, sp0 + n, scratch);
      mark("attention");
      linear(ctxm, d, pb.oca_out, 1.f, om, d, pb.oca_out_bias.data());
      mark("out_proj");
      // --- FFN: om += linear2(GELU(linear1(AdaLN(om)))): bias and GELU in the GEMM epilogue, the
      // residual as beta = 1.
      adaln_rows(om, M, T, d, eps, mod(5), mod_width, am);
      mark("adaln");
      linear(am, d, pb.ffn1, 0.f, ffm, ff, pb.ffn1_bias.data(), GemmActivation::GeluErf);
      mark("ffn1");
      linear(ffm, ff, pb.ffn2, 1.f, om, d, pb.ffn2_bias.data());
      mark("ffn2");
      for (int64_t sp = sp0; sp < sp0 + n; ++sp) {
        if (trace) to_release_layout(sp, h_out, trace->blocks[size_t(i)]);
        stage.publish(int(sp), int(i) + 2);
      }
    };

    // Sequence sp's heads: [head (144), shape_head (10), cam_head (3), joints_head (78)] as one folded
    // Linear on the non-affine LN of the final tokens (Packed::heads), written straight into
    // out (S, T, P, F) with output row stride P·F.
    const auto heads_unit = [&](int64_t sp) {
      stage.wait_for(int(sp), int(L) + 1);
      const float* hf = (L % 2 == 0 ? h : h1) + sp * T * d;  // the last block's output
      float* am = a + sp * T * d;
      layer_norm_forward_f32(hf, T, d, nullptr, nullptr, cfg_.layer_norm_eps, am, nullptr);
      gemm_f32_prepacked(T, d, am, d, pk.heads, 0.f, &out.at(sp / kPersons, 0, sp % kPersons, 0), kPersons * F,
                         pk.heads_bias.data());
      mark("heads");
    };

    for (int64_t u = next_unit.fetch_add(1); u < units; u = next_unit.fetch_add(1)) {
      if (u < L) {
        modulation_unit(u);
      } else if (u < L + SP) {
        embedding_unit(u - L);
      } else if (u < L + SP + L * block_units) {
        const int64_t b = u - L - SP;
        block_unit(b / block_units, (b % block_units) * seqs_per_unit, seqs_per_unit);
      } else {
        heads_unit(u - L - SP - L * block_units);
      }
    }
  }
}

}  // namespace stacom::models
