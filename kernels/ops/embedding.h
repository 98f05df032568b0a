// kernels/ops/embedding.h — the two sinusoidal embeddings of the velocity network
// (docs/RELEASE_NETWORKS.md §1.4), float32, computed the way the release's PyTorch modules compute
// them in float32 (naive templates in reference/embedding_ref.h).
//
// Positional encoding (model/utils.py PositionalEncoding), interleaved, a constant table:
//   div_i = exp(2i · (−ln 10000 / d)),  pe[pos, 2i] = sin(pos·div_i),  pe[pos, 2i+1] = cos(pos·div_i).
// Time embedding (SinusoidalPosEmb(dim)), all sines first, then all cosines:
//   h = dim/2,  f_i = exp(−i · ln 10000 / (h − 1)),  e[n] = [sin(t_n f_0..f_{h−1}), cos(t_n f_0..f_{h−1})].
// torch forms the float32 products (2i·c, i·c, pos·div, t·f) in float32 and then calls exp/sin/cos;
// we do the same products in float32 and evaluate exp/sin/cos in double, rounded to float32 (within
// about half an ulp of the exact value; torch's vectorised float32 functions are within 1 ulp).
#pragma once

#include <cstdint>

namespace stacom {

// pe: (max_len, d), d even.
void positional_encoding_f32(int64_t max_len, int64_t d, float* pe);

// freq: (dim/2) = f_i above.
void timestep_frequencies_f32(int64_t dim, float* freq);
// t: (n) → y: (n, dim), dim even and ≥ 4.
void timestep_embedding_forward_f32(const float* t, int64_t n, int64_t dim, float* y);
// Inverts it for t: dt[n] += Σ_i f_i·(dy_sin[n,i]·cos(t_n f_i) − dy_cos[n,i]·sin(t_n f_i)).
void timestep_embedding_backward_f32(const float* t, const float* dy, int64_t n, int64_t dim, float* dt);

}  // namespace stacom
