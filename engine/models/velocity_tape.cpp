// engine/models/velocity_tape.cpp — the release's velocity network on the autodiff tape
// (VelocityTransformer::velocity_tape, declared in velocity_transformer.h), for guidance whose loss depends on
// the network's output: the predicted clean sample x̂₁ = x + (1 − t)·f(x) (docs/ARCHITECTURE.md §6).
//
// The same network as the fused inference path (velocity_fused_forward.cpp; facts from docs/RELEASE_NETWORKS.md
// §1.4 and tools/reference/release_models.py VelocityTransformer.inference), built from the tape ops of
// kernels/autodiff (linear, layer norm, fused MHA, GELU, broadcasting arithmetic, shape ops) and the 6D → matrix
// op of engine/body/rotations.h, so that every backward used here is one that is already checked against central
// differences. Only x carries a gradient: what depends on the window and t alone — the time embedding, the
// per-frame AdaLN modulations (1 + scale, shift) of every norm, the object tokens' OCA key/value input — is
// computed once with the plain kernels and enters the tape as constants.
//
// Layout: the motion tokens are person-major, h: (S·P, T, d), so that each (sample, person) sequence is one
// attention batch item (as in the fused path); the cross-attention's other-person tokens are the same rows with
// the persons swapped (index_select), and the output is permuted back to the release's (S, T, P, F).
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/body/rotations.h"
#include "engine/features/motion_layout.h"
#include "engine/models/velocity_transformer.h"
#include "kernels/autodiff/activation.h"
#include "kernels/autodiff/attention.h"
#include "kernels/autodiff/elementwise.h"
#include "kernels/autodiff/layer_norm.h"
#include "kernels/autodiff/linear.h"
#include "kernels/autodiff/matmul.h"
#include "kernels/autodiff/shape.h"
#include "kernels/ops/activation.h"
#include "kernels/ops/layer_norm.h"
#include "kernels/ops/linear.h"

namespace stacom::models {

namespace {

using features::kHalpeDim;
using features::kNumBetas;
using features::kPoseDim;
using features::kTranslBegin;
using features::kTranslDim;

// One AdaLN's modulation for every frame, as tape constants: one_plus_scale = 1 + scale and shift, (T, d) each.
struct Modulation {
  Var one_plus_scale;
  Var shift;
};

}  // namespace

Var VelocityTransformer::velocity_tape(Tape& tape, const Window& w, Var x, float t) const {
  const int64_t T = w.frames, d = cfg_.d_model, F = kFeatureDim;
  const Tensor& x_value = tape.value(x);
  if (x_value.ndim() != 4 || x_value.dim(0) < 1 || x_value.dim(1) != T || x_value.dim(2) != kPersons ||
      x_value.dim(3) != F)
    throw std::invalid_argument("velocity transformer (tape): x: expected (S, " + std::to_string(T) +
                                ", 2, 235), got " + x_value.shape().str());
  const int64_t S = x_value.dim(0), SP = S * kPersons;
  Arena& arena = tape.arena();

  // --- Constants of (window, t). silu_emb: (T, d) = SiLU(time_mlp(t) + feature_embed(cond)).
  const Tensor temb = time_embedding(t);  // temb: (d)
  Tensor silu_emb = arena.alloc({T, d});
  for (int64_t f = 0; f < T; ++f)
    for (int64_t e = 0; e < d; ++e) silu_emb.data()[f * d + e] = w.feature_emb.data()[f * d + e] + temb.data()[e];
  activation_forward_f32(Activation::Silu, silu_emb.data(), T * d, silu_emb.data());
  // [scale | shift] = emb_layers.1(SiLU(emb)) for the norm `prefix` (chunk order scale, then shift).
  auto modulation = [&](const std::string& prefix, Tensor* scale_out = nullptr, Tensor* shift_out = nullptr) {
    Tensor mod = arena.alloc({T, 2 * d});  // mod: (T, 2d)
    linear_forward_f32(silu_emb.data(), p(prefix + ".emb_layers.1.weight").data(),
                       p(prefix + ".emb_layers.1.bias").data(), T, d, 2 * d, mod.data());
    Tensor one_plus_scale = arena.alloc({T, d}), shift = arena.alloc({T, d});  // (T, d) each
    for (int64_t f = 0; f < T; ++f)
      for (int64_t e = 0; e < d; ++e) {
        one_plus_scale.data()[f * d + e] = 1.f + mod.data()[f * 2 * d + e];
        shift.data()[f * d + e] = mod.data()[f * 2 * d + d + e];
      }
    if (scale_out) *scale_out = one_plus_scale;
    if (shift_out) *shift_out = shift;
    return Modulation{tape.constant(one_plus_scale), tape.constant(shift)};
  };
  // AdaLN: LN_{no affine, eps 1e-6}(h)·(1 + scale[t]) + shift[t]; h (SP, T, d), the modulation broadcast over SP.
  auto adaln = [&](Var h, const Modulation& m) {
    const Var normed = layer_norm(tape, h, Tensor(), Tensor(), cfg_.adaln_eps);
    return add(tape, mul(tape, normed, m.one_plus_scale), m.shift);
  };
  auto attention_params = [&](const std::string& prefix) {  // §1.4: a zero key/value after the in-projection
    return mha_params_from_state_dict([&](const std::string& n) -> const Tensor& { return p(n); }, prefix,
                                      cfg_.num_heads, /*add_zero_attn=*/true);
  };

  // --- Token embedding (§1.4.2). xp: (SP, T, F) person-major view of x.
  const Var xp = reshape(tape, permute(tape, x, {0, 2, 1, 3}), {SP, T, F});
  const Tensor& mean = global_mean();
  const Tensor& std_ = global_std();
  auto denormalise = [&](Var part, int64_t begin, int64_t end) {  // part·std[begin:end] + mean[begin:end]
    return add(tape, mul(tape, part, tape.constant(std_.slice(0, begin, end))),
               tape.constant(mean.slice(0, begin, end)));
  };
  // root: (SP·T, 3, 3) rotation_6d_to_matrix of the de-normalised root 6D, rows b1, b2, b3.
  const Var root =
      reshape(tape, body::rot6d_to_matrix(tape, denormalise(slice(tape, xp, -1, 0, 6), 0, 6)), {SP * T, 3, 3});
  const Var transl = denormalise(slice(tape, xp, -1, kTranslBegin, kTranslBegin + kTranslDim), kTranslBegin,
                                 kTranslBegin + kTranslDim);  // transl: (SP, T, 3)
  Tensor obj_translation = arena.alloc({T, 3});               // obj_translation: (T, 3) = obj_pose[t, :3, 3]
  for (int64_t f = 0; f < T; ++f)
    for (int k = 0; k < 3; ++k) obj_translation.data()[f * 3 + k] = w.obj_pose.data()[f * 16 + k * 4 + 3];
  const Var offset = reshape(tape, sub(tape, tape.constant(obj_translation), transl), {SP * T, 3, 1});
  // rel: (SP, T, 3) = Rᵀ·(object translation − transl), the object in the root frame.
  const Var rel = reshape(tape, matmul(tape, root, offset, /*transpose_a=*/true), {SP, T, 3});
  const Var motion_in = concat(tape, {xp, rel}, -1);                          // motion_in: (SP, T, 238)
  const Var pe = tape.constant(p("sequence_pos_encoder.pe").slice(0, 0, T));  // pe: (T, d)
  Var h = add(tape, linear(tape, motion_in, p("motion_embed.weight"), p("motion_embed.bias")), pe);  // h: (SP, T, d)

  // Cross-attention keys come from the other person of the same sample: batch item s·P + p reads s·P + (1 − p).
  std::vector<int64_t> other_person(static_cast<size_t>(SP));
  for (int64_t i = 0; i < SP; ++i) other_person[static_cast<size_t>(i)] = i ^ 1;

  Tensor obj_normed = arena.alloc({T, d});  // obj_normed: (T, d) LN(obj_tokens), the OCA xf_norm before modulation
  layer_norm_forward_f32(w.obj_tokens.data(), T, d, nullptr, nullptr, cfg_.adaln_eps, obj_normed.data(), nullptr);

  for (int64_t i = 0; i < cfg_.num_layers; ++i) {
    const std::string bk = "blocks." + std::to_string(i) + ".";
    // SA: h1 = h + SA(AdaLN(h)).
    const Var a = adaln(h, modulation(bk + "sa_block.norm"));
    const Var h1 = add(tape, h, multi_head_attention(tape, a, a, a, attention_params(bk + "sa_block.attention")));
    // CA: h2 = h1 + CA(AdaLN(h1), AdaLN_xf(other person's block input)). AdaLN acts per row and frame, so the
    // swap may come after it.
    const Var q_ca = adaln(h1, modulation(bk + "ca_block.norm"));
    const Var kv_ca = index_select(tape, adaln(h, modulation(bk + "ca_block.xf_norm")), 0, other_person);
    const Var h2 =
        add(tape, h1, multi_head_attention(tape, q_ca, kv_ca, kv_ca, attention_params(bk + "ca_block.attention")));
    // OCA: h3 = h2 + OCA(AdaLN(h2), AdaLN_xf(obj_tokens)); the object side is a constant (SP, T, d) copy.
    const Var q_oca = adaln(h2, modulation(bk + "object_ca_block.norm"));
    Tensor obj_scale, obj_shift;
    modulation(bk + "object_ca_block.xf_norm", &obj_scale, &obj_shift);
    Tensor obj_kv = arena.alloc({SP, T, d});  // obj_kv: (SP, T, d) the same object tokens for every batch item
    for (int64_t f = 0; f < T; ++f)
      for (int64_t e = 0; e < d; ++e) {
        const int64_t k = f * d + e;
        obj_kv.data()[k] = obj_normed.data()[k] * obj_scale.data()[k] + obj_shift.data()[k];
      }
    for (int64_t b = 1; b < SP; ++b)
      for (int64_t k = 0; k < T * d; ++k) obj_kv.data()[b * T * d + k] = obj_kv.data()[k];
    const Var obj = tape.constant(obj_kv);
    const Var h3 =
        add(tape, h2, multi_head_attention(tape, q_oca, obj, obj, attention_params(bk + "object_ca_block.attention")));
    // FFN: h = h3 + linear2(GELU(linear1(AdaLN(h3)))).
    const Var hidden = gelu(tape, linear(tape, adaln(h3, modulation(bk + "ffn.norm")), p(bk + "ffn.linear1.weight"),
                                         p(bk + "ffn.linear1.bias")));
    h = add(tape, h3, linear(tape, hidden, p(bk + "ffn.linear2.weight"), p(bk + "ffn.linear2.bias")));
  }

  // Heads (§1.4.7): [head (144), shape_head (10), cam_head (3), joints_head (78)], each LN (affine) + Linear.
  std::vector<Var> parts;
  for (const char* name : {"head", "shape_head", "cam_head", "joints_head"}) {
    const std::string n = name;
    const Var normed = layer_norm(tape, h, p(n + ".0.weight"), p(n + ".0.bias"), cfg_.layer_norm_eps);
    parts.push_back(linear(tape, normed, p(n + ".1.weight"), p(n + ".1.bias")));
  }
  static_assert(kPoseDim + kNumBetas + kTranslDim + kHalpeDim == kFeatureDim, "the heads cover the 235 features");
  const Var out = concat(tape, parts, -1);                                      // out: (SP, T, F)
  return permute(tape, reshape(tape, out, {S, kPersons, T, F}), {0, 2, 1, 3});  // (S, T, P, F)
}

}  // namespace stacom::models
