// kernels/ops/layer_norm_avx2.cpp — AVX2+FMA row kernels of layer norm (compiled with -mavx2 -mfma
// only; reached through the dispatch in layer_norm.cpp on CPUs without AVX-512). The three sweeps of
// layer_norm_avx512.cpp with 8 lanes, two accumulators per quantity, masked tails (kernels/ops/simd_avx2.h).
#include <cmath>

#include "kernels/ops/layer_norm.h"
#include "kernels/ops/simd_avx2.h"

namespace stacom {

using namespace simd_avx2;

LayerNormRowStats layer_norm_forward_row_avx2(const float* x, int64_t d, const float* gamma, const float* beta,
                                              float eps, float* y) {
  // x, y: (d). Sweep 1: first estimate m₀ of the mean (masked-off lanes load 0).
  __m256 acc0 = _mm256_setzero_ps(), acc1 = _mm256_setzero_ps();
  int64_t j = 0;
  for (; j + 16 <= d; j += 16) {
    acc0 = _mm256_add_ps(acc0, _mm256_loadu_ps(x + j));
    acc1 = _mm256_add_ps(acc1, _mm256_loadu_ps(x + j + 8));
  }
  for (; j < d; j += 8) acc0 = _mm256_add_ps(acc0, _mm256_maskload_ps(x + j, tail_mask(d - j)));
  const float m0 = hsum(_mm256_add_ps(acc0, acc1)) / float(d);
  // Sweep 2: moments about m₀ (tail lanes must not count: mask the centred value too).
  const __m256 vm0 = _mm256_set1_ps(m0);
  __m256 s1a = _mm256_setzero_ps(), s1b = _mm256_setzero_ps(), s2a = _mm256_setzero_ps(), s2b = _mm256_setzero_ps();
  for (j = 0; j + 16 <= d; j += 16) {
    const __m256 ca = _mm256_sub_ps(_mm256_loadu_ps(x + j), vm0);
    const __m256 cb = _mm256_sub_ps(_mm256_loadu_ps(x + j + 8), vm0);
    s1a = _mm256_add_ps(s1a, ca);
    s1b = _mm256_add_ps(s1b, cb);
    s2a = _mm256_fmadd_ps(ca, ca, s2a);
    s2b = _mm256_fmadd_ps(cb, cb, s2b);
  }
  for (; j < d; j += 8) {
    const __m256i k = tail_mask(d - j);
    const __m256 c = _mm256_and_ps(_mm256_castsi256_ps(k), _mm256_sub_ps(_mm256_maskload_ps(x + j, k), vm0));
    s1a = _mm256_add_ps(s1a, c);
    s2a = _mm256_fmadd_ps(c, c, s2a);
  }
  const float shift = hsum(_mm256_add_ps(s1a, s1b)) / float(d);
  const float s2 = hsum(_mm256_add_ps(s2a, s2b));
  const float var = std::fmax(s2 / float(d) - shift * shift, 0.f);
  const float rstd = 1.f / std::sqrt(var + eps);
  // Sweep 3: y = ((x − m₀) − shift)·r·γ + β.
  const __m256 vshift = _mm256_set1_ps(shift), vrstd = _mm256_set1_ps(rstd);
  for (j = 0; j < d; j += 8) {
    const __m256i k = tail_mask(d - j);
    __m256 v = _mm256_mul_ps(_mm256_sub_ps(_mm256_sub_ps(_mm256_maskload_ps(x + j, k), vm0), vshift), vrstd);
    if (gamma) v = _mm256_mul_ps(v, _mm256_maskload_ps(gamma + j, k));
    if (beta) v = _mm256_add_ps(v, _mm256_maskload_ps(beta + j, k));
    _mm256_maskstore_ps(y + j, k, v);
  }
  return {m0, shift, rstd};
}

void layer_norm_backward_row_avx2(const float* x, const LayerNormRowStats& st, const float* dy, int64_t d,
                                  const float* gamma, float* dx) {
  // x, dy, dx: (d). One element normalises to a constant: the gradient is exactly 0 (see the AVX-512
  // kernel on why this is said explicitly).
  if (d == 1) return;
  // Sweep 1: Σg and Σg·x̂ with g = dy·γ (tail lanes load 0), x̂ = ((x − mean_hi) − mean_lo)·r.
  const __m256 vhi = _mm256_set1_ps(st.mean_hi), vlo = _mm256_set1_ps(st.mean_lo), vrstd = _mm256_set1_ps(st.rstd);
  __m256 sg = _mm256_setzero_ps(), sgx = _mm256_setzero_ps();
  for (int64_t j = 0; j < d; j += 8) {
    const __m256i k = tail_mask(d - j);
    __m256 g = _mm256_maskload_ps(dy + j, k);
    if (gamma) g = _mm256_mul_ps(g, _mm256_maskload_ps(gamma + j, k));
    const __m256 xhat = _mm256_mul_ps(_mm256_sub_ps(_mm256_sub_ps(_mm256_maskload_ps(x + j, k), vhi), vlo), vrstd);
    sg = _mm256_add_ps(sg, g);
    sgx = _mm256_fmadd_ps(g, xhat, sgx);
  }
  const __m256 mean_g = _mm256_set1_ps(hsum(sg) / float(d)), mean_gx = _mm256_set1_ps(hsum(sgx) / float(d));
  // Sweep 2: dx += r·(g − mean(g) − x̂·mean(g·x̂)).
  for (int64_t j = 0; j < d; j += 8) {
    const __m256i k = tail_mask(d - j);
    __m256 g = _mm256_maskload_ps(dy + j, k);
    if (gamma) g = _mm256_mul_ps(g, _mm256_maskload_ps(gamma + j, k));
    const __m256 xhat = _mm256_mul_ps(_mm256_sub_ps(_mm256_sub_ps(_mm256_maskload_ps(x + j, k), vhi), vlo), vrstd);
    const __m256 inner = _mm256_fnmadd_ps(xhat, mean_gx, _mm256_sub_ps(g, mean_g));
    _mm256_maskstore_ps(dx + j, k, _mm256_fmadd_ps(vrstd, inner, _mm256_maskload_ps(dx + j, k)));
  }
}

}  // namespace stacom
