// engine/models/velocity_packing.h — the fused velocity path's weights (VelocityTransformer::Packed), packed
// once at construction into the GEMM micro-kernel's panel layout (kernels/gemm/gemm_prepacked.h) instead of
// on every GEMM call: every Linear, the six AdaLN modulation layers of each block, the four heads folded into
// one. Internal to engine/models (velocity_packing.cpp builds it, velocity_fused_forward.cpp reads it).
#pragma once

#include <vector>

#include "engine/models/velocity_transformer.h"
#include "kernels/gemm/gemm_prepacked.h"

namespace stacom::models {

// A block's AdaLNs in the order of their modulations (Packed::Block::adaln, the forward's mod(j)).
inline constexpr int kAdaLnPerBlock = 6;  // sa.norm, ca.norm, ca.xf_norm, oca.norm, oca.xf_norm, ffn.norm
inline constexpr const char* kAdaLnNames[kAdaLnPerBlock] = {"sa_block.norm",           "ca_block.norm",
                                                            "ca_block.xf_norm",        "object_ca_block.norm",
                                                            "object_ca_block.xf_norm", "ffn.norm"};

struct VelocityTransformer::Packed {
  PrepackedB motion_embed;  // (238 → d)
  struct Block {
    // The block's six AdaLN emb_layers.1 (order kAdaLnNames), weight (2d, d) each, and their biases
    // (2d) with 1 added to the scale half, so that the GEMM writes [1 + scale | shift] (the factor the
    // AdaLN multiplies by; the +1 then costs nothing). Six GEMMs rather than one stacked (6·2d)-wide
    // one, so that each AdaLN's modulations land contiguous, (T, 2d), and the AdaLN reads one frame's
    // row per token row in order.
    PrepackedB adaln[kAdaLnPerBlock];
    Tensor adaln_bias[kAdaLnPerBlock];
    PrepackedB sa_qkv;       // in_proj (d → 3d)
    PrepackedB ca_q, ca_kv;  // in_proj rows [0, d) and [d, 3d)
    PrepackedB oca_q, oca_kv;
    PrepackedB sa_out, ca_out, oca_out;  // out_proj (d → d)
    PrepackedB ffn1, ffn2;               // d → ff → d
    // Biases (views of the state_dict tensors): in_proj (3d), out_proj (d), ffn (ff), (d).
    Tensor sa_in_bias, ca_in_bias, oca_in_bias, sa_out_bias, ca_out_bias, oca_out_bias, ffn1_bias, ffn2_bias;
  };
  std::vector<Block> blocks;
  // The four heads (head, shape_head, cam_head, joints_head), each LN(affine) → Linear, as one Linear
  // on the non-affine LN x̂ of the final tokens: W_i·(x̂ ⊙ γ_i + β_i) + b_i = (W_i diag γ_i)·x̂ + (W_i·β_i + b_i),
  // folded in double; rows in the output's feature order (144 + 10 + 3 + 78 = 235).
  PrepackedB heads;
  Tensor heads_bias;  // (235)

  Packed(const VelocityConfig& cfg, const VelocityTransformer& net);
};

}  // namespace stacom::models
