// engine/models/velocity_packing.cpp — see velocity_packing.h.
#include "engine/models/velocity_packing.h"

#include <stdexcept>
#include <string>

namespace stacom::models {

VelocityTransformer::Packed::Packed(const VelocityConfig& cfg, const VelocityTransformer& net) {
  const int64_t d = cfg.d_model, L = cfg.num_layers, ff = cfg.ff_size;
  const auto P = [&](const std::string& name) -> const Tensor& { return net.param(name); };
  // Each weight with the faster GEMM for its shape (one-level Strassen for the 512-and-wider ones:
  // kernels/gemm/gemm_strassen.cpp), or Classic everywhere with STACOM_STRASSEN=0.
  const auto pack = [](const float* w, int64_t out, int64_t in) {
    return PrepackedB::linear_weight(w, out, in, PrepackedB::fastest_algorithm(in, out));
  };
  const auto linear = [&](const std::string& prefix) {
    const Tensor& w = P(prefix + ".weight");
    return pack(w.data(), w.dim(0), w.dim(1));
  };
  motion_embed = linear("motion_embed");
  for (int64_t i = 0; i < L; ++i) {
    const std::string bk = "blocks." + std::to_string(i) + ".";
    Block b;
    for (int j = 0; j < kAdaLnPerBlock; ++j) {
      const std::string prefix = bk + kAdaLnNames[j] + ".emb_layers.1";
      b.adaln[j] = linear(prefix);
      b.adaln_bias[j] = P(prefix + ".bias").clone();
      for (int64_t e = 0; e < d; ++e) b.adaln_bias[j].data()[e] += 1.f;
    }
    b.sa_in_bias = P(bk + "sa_block.attention.in_proj_bias");
    b.ca_in_bias = P(bk + "ca_block.attention.in_proj_bias");
    b.oca_in_bias = P(bk + "object_ca_block.attention.in_proj_bias");
    b.sa_out_bias = P(bk + "sa_block.attention.out_proj.bias");
    b.ca_out_bias = P(bk + "ca_block.attention.out_proj.bias");
    b.oca_out_bias = P(bk + "object_ca_block.attention.out_proj.bias");
    b.ffn1_bias = P(bk + "ffn.linear1.bias");
    b.ffn2_bias = P(bk + "ffn.linear2.bias");
    b.sa_qkv = pack(P(bk + "sa_block.attention.in_proj_weight").data(), 3 * d, d);
    const float* ca = P(bk + "ca_block.attention.in_proj_weight").data();
    b.ca_q = pack(ca, d, d);
    b.ca_kv = pack(ca + d * d, 2 * d, d);
    const float* oca = P(bk + "object_ca_block.attention.in_proj_weight").data();
    b.oca_q = pack(oca, d, d);
    b.oca_kv = pack(oca + d * d, 2 * d, d);
    b.sa_out = linear(bk + "sa_block.attention.out_proj");
    b.ca_out = linear(bk + "ca_block.attention.out_proj");
    b.oca_out = linear(bk + "object_ca_block.attention.out_proj");
    b.ffn1 = linear(bk + "ffn.linear1");
    b.ffn2 = linear(bk + "ffn.linear2");
    if (b.ffn1.n() != ff || b.ffn2.k() != ff) throw std::logic_error("velocity transformer: ffn sizes");
    blocks.push_back(std::move(b));
  }
  {
    const char* const names[4] = {"head", "shape_head", "cam_head", "joints_head"};
    Tensor folded({kFeatureDim, d});  // folded: (235, d)
    heads_bias = Tensor({kFeatureDim});
    int64_t row = 0;
    for (const char* n : names) {
      const std::string name = n;
      const Tensor& gamma = P(name + ".0.weight");  // (d)
      const Tensor& beta = P(name + ".0.bias");     // (d)
      const Tensor& w = P(name + ".1.weight");      // (width, d)
      const Tensor& b = P(name + ".1.bias");        // (width)
      for (int64_t o = 0; o < w.dim(0); ++o, ++row) {
        double acc = b.data()[o];
        for (int64_t e = 0; e < d; ++e) {
          const double we = w.data()[o * d + e];
          folded.data()[row * d + e] = float(we * double(gamma.data()[e]));
          acc += we * double(beta.data()[e]);
        }
        heads_bias.data()[row] = float(acc);
      }
    }
    if (row != kFeatureDim) throw std::logic_error("velocity transformer: head widths do not sum to 235");
    heads = pack(folded.data(), kFeatureDim, d);
  }
}

}  // namespace stacom::models
