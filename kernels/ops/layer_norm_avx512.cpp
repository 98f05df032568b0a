// kernels/ops/layer_norm_avx512.cpp — AVX-512 row kernels of layer norm (compiled with -mavx512f
// only; reached through the dispatch in layer_norm.cpp). Same three sweeps as the generic kernel:
// 16-lane partial sums (two accumulators per quantity to hide the add latency), folded in a fixed
// order, the row tail through masked loads and stores (kernels/ops/simd_avx512.h).
#include <cmath>

#include "kernels/ops/layer_norm.h"
#include "kernels/ops/simd_avx512.h"

namespace stacom {

using namespace simd_avx512;

LayerNormRowStats layer_norm_forward_row_avx512(const float* x, int64_t d, const float* gamma, const float* beta,
                                                float eps, float* y) {
  // x, y: (d). Sweep 1: first estimate m₀ of the mean.
  __m512 acc0 = _mm512_setzero_ps(), acc1 = _mm512_setzero_ps();
  int64_t j = 0;
  for (; j + 32 <= d; j += 32) {
    acc0 = _mm512_add_ps(acc0, _mm512_loadu_ps(x + j));
    acc1 = _mm512_add_ps(acc1, _mm512_loadu_ps(x + j + 16));
  }
  for (; j < d; j += 16) acc0 = _mm512_add_ps(acc0, _mm512_maskz_loadu_ps(tail_mask(d - j), x + j));
  const float m0 = hsum(_mm512_add_ps(acc0, acc1)) / float(d);
  // Sweep 2: moments about m₀ (masked-off tail lanes load 0 and must not count: mask c too).
  const __m512 vm0 = _mm512_set1_ps(m0);
  __m512 s1a = _mm512_setzero_ps(), s1b = _mm512_setzero_ps();
  __m512 s2a = _mm512_setzero_ps(), s2b = _mm512_setzero_ps();
  for (j = 0; j + 32 <= d; j += 32) {
    const __m512 ca = _mm512_sub_ps(_mm512_loadu_ps(x + j), vm0);
    const __m512 cb = _mm512_sub_ps(_mm512_loadu_ps(x + j + 16), vm0);
    s1a = _mm512_add_ps(s1a, ca);
    s1b = _mm512_add_ps(s1b, cb);
    s2a = _mm512_fmadd_ps(ca, ca, s2a);
    s2b = _mm512_fmadd_ps(cb, cb, s2b);
  }
  for (; j < d; j += 16) {
    const __mmask16 m = tail_mask(d - j);
    const __m512 c = _mm512_maskz_sub_ps(m, _mm512_maskz_loadu_ps(m, x + j), vm0);
    s1a = _mm512_add_ps(s1a, c);
    s2a = _mm512_fmadd_ps(c, c, s2a);
  }
  const float shift = hsum(_mm512_add_ps(s1a, s1b)) / float(d);
  const float s2 = hsum(_mm512_add_ps(s2a, s2b));
  const float var = std::fmax(s2 / float(d) - shift * shift, 0.f);
  const float rstd = 1.f / std::sqrt(var + eps);
  // Sweep 3: y = ((x − m₀) − shift)·r·γ + β (x − m₀ is exact near m₀: see the generic kernel).
  const __m512 vshift = _mm512_set1_ps(shift), vrstd = _mm512_set1_ps(rstd);
  for (j = 0; j < d; j += 16) {
    const __mmask16 m = tail_mask(d - j);
    const __m512 c = _mm512_sub_ps(_mm512_sub_ps(_mm512_maskz_loadu_ps(m, x + j), vm0), vshift);
    __m512 v = _mm512_mul_ps(c, vrstd);
    if (gamma) v = _mm512_mul_ps(v, _mm512_maskz_loadu_ps(m, gamma + j));
    if (beta) v = _mm512_add_ps(v, _mm512_maskz_loadu_ps(m, beta + j));
    _mm512_mask_storeu_ps(y + j, m, v);
  }
  return {m0, shift, rstd};
}

void layer_norm_backward_row_avx512(const float* x, const LayerNormRowStats& st, const float* dy, int64_t d,
                                    const float* gamma, float* dx) {
  // x, dy, dx: (d). A row of one element normalises to x̂ = 0 whatever x (y = β): the gradient is
  // exactly 0. Said explicitly because the compiler contracts g − mean(g) into fmsub(dy, γ, mean(g)),
  // which leaves dy·γ's rounding error times r = 1/√ε instead of 0.
  if (d == 1) return;
  // Sweep 1: Σg and Σg·x̂ with g = dy·γ (tail lanes load 0, so g = 0 there), x̂ = ((x − mean_hi) − mean_lo)·r.
  const __m512 vhi = _mm512_set1_ps(st.mean_hi), vlo = _mm512_set1_ps(st.mean_lo), vrstd = _mm512_set1_ps(st.rstd);
  __m512 sg = _mm512_setzero_ps(), sgx = _mm512_setzero_ps();
  for (int64_t j = 0; j < d; j += 16) {
    const __mmask16 m = tail_mask(d - j);
    __m512 g = _mm512_maskz_loadu_ps(m, dy + j);
    if (gamma) g = _mm512_mul_ps(g, _mm512_maskz_loadu_ps(m, gamma + j));
    const __m512 xhat = _mm512_mul_ps(_mm512_sub_ps(_mm512_sub_ps(_mm512_maskz_loadu_ps(m, x + j), vhi), vlo), vrstd);
    sg = _mm512_add_ps(sg, g);
    sgx = _mm512_fmadd_ps(g, xhat, sgx);
  }
  const __m512 mean_g = _mm512_set1_ps(hsum(sg) / float(d));
  const __m512 mean_gx = _mm512_set1_ps(hsum(sgx) / float(d));
  // Sweep 2: dx += r·(g − mean(g) − x̂·mean(g·x̂)).
  for (int64_t j = 0; j < d; j += 16) {
    const __mmask16 m = tail_mask(d - j);
    __m512 g = _mm512_maskz_loadu_ps(m, dy + j);
    if (gamma) g = _mm512_mul_ps(g, _mm512_maskz_loadu_ps(m, gamma + j));
    const __m512 xhat = _mm512_mul_ps(_mm512_sub_ps(_mm512_sub_ps(_mm512_maskz_loadu_ps(m, x + j), vhi), vlo), vrstd);
    const __m512 inner = _mm512_fnmadd_ps(xhat, mean_gx, _mm512_sub_ps(g, mean_g));
    _mm512_mask_storeu_ps(dx + j, m, _mm512_fmadd_ps(vrstd, inner, _mm512_maskz_loadu_ps(m, dx + j)));
  }
}

}  // namespace stacom
