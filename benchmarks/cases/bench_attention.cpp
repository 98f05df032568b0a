// benchmarks/cases/bench_attention.cpp — attention and layer norm at the release's shapes:
//   attention          the core of one nn.MultiheadAttention(512, 8, add_zero_attn) call on 128 tokens:
//                      8 heads × 64, 128 queries, 128 keys + the zero key (129 logits a row),
//                      P = softmax(q·kᵀ/8), ctx = P·v — on already projected q, k, v; Eigen peer
//   attention_mha      the whole self-attention forward (in-projection 512 → 1536, core, out-projection),
//                      inference path
//   attention_mha_grad the same forward with saved buffers plus the input-gradient backward
//   layer_norm         256 rows (2 persons × 128 frames) × 512, non-affine, eps 1e-6 (AdaLN); Eigen peer
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "benchmarks/eigen_peer.h"
#include "benchmarks/harness.h"
#include "kernels/arena.h"
#include "kernels/ops/attention.h"
#include "kernels/ops/layer_norm.h"
#include "kernels/ops/softmax.h"

namespace {

using namespace stacom;
using namespace stacom::bench;

constexpr int64_t kTokens = 128, kEmbed = 512, kHeads = 8, kHeadDim = 64;

std::vector<float> random_vector(size_t n, unsigned seed, float scale = 1.f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  return v;
}

MhaShape release_shape() {
  MhaShape s;
  s.batch = 1;
  s.q_len = kTokens;
  s.kv_len = kTokens;
  s.embed_dim = kEmbed;
  s.num_heads = kHeads;
  s.batch_first = true;
  s.add_zero_attn = true;
  return s;
}

// Projected q, k, v (128, 512) each, and the output ctx (128, 512).
struct CoreData {
  std::vector<float> q = random_vector(size_t(kTokens * kEmbed), 1, 2.f);
  std::vector<float> k = random_vector(size_t(kTokens * kEmbed), 2, 2.f);
  std::vector<float> v = random_vector(size_t(kTokens * kEmbed), 3);
  std::vector<float> ctx = std::vector<float>(size_t(kTokens * kEmbed));
  Arena arena;
};

// q·kᵀ and P·v per head: 2·L·S·D each, over the 128 real keys (the zero key's logit is the constant 0).
constexpr double kCoreFlops = double(kHeads) * 2.0 * (2.0 * kTokens * kTokens * kHeadDim);

Peer eigen_core_peer() {
  Peer p;
  p.name = "eigen";
  p.setup = [](const Context& ctx) {
    require_eigen_peer();
    eigen_peer_set_threads(ctx.threads);
    auto d = std::make_shared<CoreData>();
    return Work([d] {
      eigen_peer_attention(kTokens, kHeads, kHeadDim, 1.f / std::sqrt(float(kHeadDim)), d->q.data(), d->k.data(),
                           d->v.data(), d->ctx.data());
      do_not_optimise(d->ctx.data());
    });
  };
  p.kernel = eigen_peer_kernel;
  return p;
}

// The self-attention weights and input.
struct MhaData {
  MhaShape shape = release_shape();
  std::vector<float> in_w = random_vector(size_t(3 * kEmbed * kEmbed), 4, 0.044f);
  std::vector<float> in_b = random_vector(size_t(3 * kEmbed), 5, 0.1f);
  std::vector<float> out_w = random_vector(size_t(kEmbed * kEmbed), 6, 0.044f);
  std::vector<float> out_b = random_vector(size_t(kEmbed), 7, 0.1f);
  std::vector<float> x = random_vector(size_t(kTokens * kEmbed), 8);
  std::vector<float> dy = random_vector(size_t(kTokens * kEmbed), 9);
  std::vector<float> y = std::vector<float>(size_t(kTokens * kEmbed));
  std::vector<float> dx = std::vector<float>(size_t(kTokens * kEmbed));
  Arena arena;
  MhaWeights weights() const { return {in_w.data(), in_b.data(), out_w.data(), out_b.data()}; }
};

constexpr double kProjectionFlops = 2.0 * kTokens * kEmbed * (3 * kEmbed) + 2.0 * kTokens * kEmbed * kEmbed;

}  // namespace

STACOM_BENCH_CASES(attention) {
  std::vector<Case> cases;
  {
    Case c;
    c.name = "attention";
    c.description = "attention core: 8 heads × 64, 128 queries, 129 keys (128 + zero key), softmax fused";
    c.flops = kCoreFlops;
    c.setup = [](const Context&) {
      auto d = std::make_shared<CoreData>();
      return Work([d] {
        const MhaShape s = release_shape();
        const SeqView q{d->q.data(), kTokens * kEmbed, kEmbed}, k{d->k.data(), kTokens * kEmbed, kEmbed},
            v{d->v.data(), kTokens * kEmbed, kEmbed}, out{d->ctx.data(), kTokens * kEmbed, kEmbed};
        d->arena.reset();
        attention_core_forward_f32(s, q, k, v, nullptr, nullptr, out, d->arena);
        do_not_optimise(d->ctx.data());
      });
    };
    c.kernel = [] { return std::string("gemm_f32 per head + softmax_") + softmax_variant(); };
    c.peers = {eigen_core_peer()};
    cases.push_back(std::move(c));
  }
  {
    Case c;
    c.name = "attention_mha";
    c.description = "nn.MultiheadAttention(512, 8, add_zero_attn) self-attention forward, 128 tokens, inference";
    c.flops = kProjectionFlops + kCoreFlops;
    c.setup = [](const Context&) {
      auto d = std::make_shared<MhaData>();
      return Work([d] {
        d->arena.reset();
        mha_forward_f32(d->shape, d->weights(), MhaInputs::SelfAttention, d->x.data(), d->x.data(), d->x.data(),
                        nullptr, d->y.data(), d->arena, nullptr);
        do_not_optimise(d->y.data());
      });
    };
    cases.push_back(std::move(c));
  }
  {
    Case c;
    c.name = "attention_mha_grad";
    c.description = "the same MHA forward with saved buffers + input-gradient backward (guidance)";
    // Backward: dctx (2·L·E·E), per head dP, dv, dq, dk (4 × 2·L·S·D), dx (2·L·3E·E).
    c.flops = 2 * kProjectionFlops + 3 * kCoreFlops;
    c.setup = [](const Context&) {
      auto d = std::make_shared<MhaData>();
      return Work([d] {
        d->arena.reset();
        MhaSaved saved;
        mha_forward_f32(d->shape, d->weights(), MhaInputs::SelfAttention, d->x.data(), d->x.data(), d->x.data(),
                        nullptr, d->y.data(), d->arena, &saved);
        mha_backward_f32(d->shape, d->weights(), MhaInputs::SelfAttention, saved, d->dy.data(), d->dx.data(), nullptr,
                         nullptr, d->arena);
        do_not_optimise(d->dx.data());
      });
    };
    cases.push_back(std::move(c));
  }
  return cases;
}

namespace {

constexpr int64_t kLnRows = 256, kLnWidth = 512;

struct LayerNormData {
  std::vector<float> x = random_vector(size_t(kLnRows * kLnWidth), 11, 3.f);
  std::vector<float> y = std::vector<float>(size_t(kLnRows * kLnWidth));
};

}  // namespace

STACOM_BENCH_CASE(layer_norm) {
  Case c;
  c.name = "layer_norm";
  c.description = "layer norm, 256 rows × 512, non-affine, eps 1e-6 (AdaLN), inference";
  c.setup = [](const Context&) {
    auto d = std::make_shared<LayerNormData>();
    return Work([d] {
      layer_norm_forward_f32(d->x.data(), kLnRows, kLnWidth, nullptr, nullptr, 1e-6f, d->y.data(), nullptr);
      do_not_optimise(d->y.data());
    });
  };
  c.kernel = [] { return std::string("layer_norm_") + layer_norm_variant(); };
  Peer eigen;
  eigen.name = "eigen";
  eigen.setup = [](const Context&) {
    require_eigen_peer();
    auto d = std::make_shared<LayerNormData>();
    return Work([d] {
      eigen_peer_layer_norm(kLnRows, kLnWidth, 1e-6f, d->x.data(), d->y.data());
      do_not_optimise(d->y.data());
    });
  };
  eigen.kernel = eigen_peer_kernel;
  c.peers = {eigen};
  return c;
}
