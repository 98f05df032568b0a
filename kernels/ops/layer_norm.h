// kernels/ops/layer_norm.h — layer normalisation over the last dimension (PyTorch nn.LayerNorm
// semantics: biased variance, eps inside the square root), float32 forward and input-gradient backward.
// The naive templates are in reference/layer_norm_ref.h.
//
//   y = (x − μ)·r·γ + β,  r = 1/√(σ² + ε);   saved per row for the backward: μ and r.
//
// μ is kept as an unevaluated sum mean_hi + mean_lo (m₀ and the shift below): with |μ| ≫ σ a float μ
// is off by half an ulp of |μ|, which would be a relative error of ulp(|μ|)/σ in x − μ; x − mean_hi is
// exact near m₀ (Sterbenz), so (x − mean_hi) − mean_lo keeps the centred value's digits.
//
// The release uses affine LNs with ε = 1e-5 and AdaLN's non-affine LN with ε = 1e-6 on rows of
// 512 and 1024. The optimised kernel keeps a row in L1 and sweeps it three times (shifted moments,
// then the output): the moments are Σ(x − m₀) and Σ(x − m₀)² about a first estimate m₀ of the mean,
// so rows with a large mean and a small spread keep their digits (a one-sweep Σx, Σx² would not).
// Each row is computed by one thread in a fixed order: results do not depend on the thread count.
#pragma once

#include <cstdint>

namespace stacom {

// What the forward saves per row for the backward.
struct LayerNormRowStats {
  float mean_hi = 0;  // m₀, a first estimate of the mean
  float mean_lo = 0;  // μ − m₀
  float rstd = 0;     // 1/√(σ² + ε)
  double mean() const { return double(mean_hi) + double(mean_lo); }
};

// x, y: (rows, d) contiguous; gamma, beta: (d) or nullptr (non-affine); stats: (rows) or nullptr when
// no backward will follow (inference).
void layer_norm_forward_f32(const float* x, int64_t rows, int64_t d, const float* gamma, const float* beta, float eps,
                            float* y, LayerNormRowStats* stats);

// The release's AdaLN (model/layers.py: LN without affine, then ·(1 + scale) + shift) as one affine
// LN whose γ and β change with the row: row r uses γ = gamma + (r % period)·mod_stride and
// β = beta + (r % period)·mod_stride, i.e. y = x̂·γ_t + β_t with per-frame γ_t = 1 + scale_t and
// β_t = shift_t when the rows of a sequence are its frames. One call, one sweep of the row kernel per
// row (instead of an LN pass then a modulation pass). x, y: (rows, d); no stats (inference only).
void layer_norm_modulated_forward_f32(const float* x, int64_t rows, int64_t d, float eps, const float* gamma,
                                      const float* beta, int64_t mod_stride, int64_t period, float* y);

// Inverts y = x̂·γ + β, x̂ = (x − μ)·r:  g = dy·γ,  dx += r·(g − mean(g) − x̂·mean(g·x̂)). ADDS into dx.
// x, dy, dx: (rows, d); stats: (rows) from the forward; gamma: (d) or nullptr.
void layer_norm_backward_f32(const float* x, const LayerNormRowStats* stats, const float* dy, int64_t rows, int64_t d,
                             const float* gamma, float* dx);

// The variants behind the dispatch, exposed for tests and benchmarks. One row each.
LayerNormRowStats layer_norm_forward_row_generic(const float* x, int64_t d, const float* gamma, const float* beta,
                                                 float eps, float* y);
void layer_norm_backward_row_generic(const float* x, const LayerNormRowStats& stats, const float* dy, int64_t d,
                                     const float* gamma, float* dx);
LayerNormRowStats layer_norm_forward_row_avx512(const float* x, int64_t d, const float* gamma, const float* beta,
                                                float eps, float* y);
void layer_norm_backward_row_avx512(const float* x, const LayerNormRowStats& stats, const float* dy, int64_t d,
                                    const float* gamma, float* dx);
LayerNormRowStats layer_norm_forward_row_avx2(const float* x, int64_t d, const float* gamma, const float* beta,
                                              float eps, float* y);
void layer_norm_backward_row_avx2(const float* x, const LayerNormRowStats& stats, const float* dy, int64_t d,
                                  const float* gamma, float* dx);

// Which variant layer_norm_*_f32 use: "avx512", "avx2" or "generic" (from kernels/cpu.h active_isa()).
const char* layer_norm_variant();

}  // namespace stacom
