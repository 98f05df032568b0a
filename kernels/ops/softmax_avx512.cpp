// kernels/ops/softmax_avx512.cpp — AVX-512 softmax rows (compiled with -mavx512f only; reached
// through the dispatch in softmax.cpp), with a vector exp.
//
// exp(x), x ≤ 0 after the max is subtracted: x = n·ln2 + r with n = round(x·log₂e) and
// |r| ≤ ln2/2 (ln2 split in two constants so n·ln2 is exact, Cody–Waite), e^r by the degree-7
// polynomial of Cephes' expf (S. L. Moshier, Cephes Math Library, expf.c: coefficients below),
// then 2ⁿ applied with vscalefps, which also produces the subnormal results and 0 correctly.
// Inputs are clamped from below at −104 (e^−104 < the smallest subnormal), which maps −inf to 0
// without NaNs; the clamp is written max(lo, x) so a NaN x stays NaN.
// GCC 12 reports a false "(may be) used uninitialized" inside avx512fintrin.h (its
// _mm512_undefined_ps() idiom) where intrinsics are inlined; silenced for that header only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <limits>

#include "kernels/ops/softmax.h"

namespace stacom {

namespace {

__mmask16 tail_mask(int64_t remaining) {
  return remaining >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << remaining) - 1u);
}

// Horizontal folds in a fixed tree order.
float hsum(__m512 v) {
  const __m256 lo = _mm512_castps512_ps256(v);
  const __m256 hi = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1));
  const __m256 s8 = _mm256_add_ps(lo, hi);
  const __m128 s4 = _mm_add_ps(_mm256_castps256_ps128(s8), _mm256_extractf128_ps(s8, 1));
  const __m128 s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
  return _mm_cvtss_f32(_mm_add_ss(s2, _mm_shuffle_ps(s2, s2, 1)));
}

float hmax(__m512 v) {
  const __m256 lo = _mm512_castps512_ps256(v);
  const __m256 hi = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1));
  const __m256 m8 = _mm256_max_ps(lo, hi);
  const __m128 m4 = _mm_max_ps(_mm256_castps256_ps128(m8), _mm256_extractf128_ps(m8, 1));
  const __m128 m2 = _mm_max_ps(m4, _mm_movehl_ps(m4, m4));
  return _mm_cvtss_f32(_mm_max_ss(m2, _mm_shuffle_ps(m2, m2, 1)));
}

__m512 exp_nonpositive(__m512 x) {
  x = _mm512_max_ps(_mm512_set1_ps(-104.f), x);  // MAXPS returns its second operand on NaN
  const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  // r = x − n·ln2, ln2 = 0.693359375 − 2.12194440e-4 (Cephes' C1, C2).
  __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693359375f), x);
  r = _mm512_fnmadd_ps(n, _mm512_set1_ps(-2.12194440e-4f), r);
  __m512 p = _mm512_set1_ps(1.9875691500e-4f);
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.3981999507e-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(8.3334519073e-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(4.1665795894e-2f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.6666665459e-1f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(5.0000001201e-1f));
  // e^r ≈ 1 + r + r²·p
  p = _mm512_fmadd_ps(p, _mm512_mul_ps(r, r), _mm512_add_ps(r, _mm512_set1_ps(1.f)));
  return _mm512_scalef_ps(p, n);
}

}  // namespace

void softmax_row_avx512(const float* x, int64_t n, float* y) {
  // x, y: (n). Sweep 1: the row max (tail lanes read −inf).
  const __m512 neg_inf = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
  __m512 vmax = neg_inf;
  __mmask16 nan_seen = 0;
  for (int64_t j = 0; j < n; j += 16) {
    const __m512 v = _mm512_mask_loadu_ps(neg_inf, tail_mask(n - j), x + j);
    nan_seen |= _mm512_cmp_ps_mask(v, v, _CMP_UNORD_Q);
    vmax = _mm512_max_ps(vmax, v);
  }
  const float m = hmax(vmax);
  if (nan_seen || m == -std::numeric_limits<float>::infinity()) {  // as torch: NaN row
    for (int64_t j = 0; j < n; ++j) y[j] = std::numeric_limits<float>::quiet_NaN();
    return;
  }
  // Sweep 2: e = exp(x − m) into y, and Σe (masked-off lanes add 0).
  const __m512 vm = _mm512_set1_ps(m);
  __m512 sum = _mm512_setzero_ps();
  for (int64_t j = 0; j < n; j += 16) {
    const __mmask16 k = tail_mask(n - j);
    const __m512 e = _mm512_maskz_mov_ps(k, exp_nonpositive(_mm512_sub_ps(_mm512_maskz_loadu_ps(k, x + j), vm)));
    sum = _mm512_add_ps(sum, e);
    _mm512_mask_storeu_ps(y + j, k, e);
  }
  // Sweep 3: normalise.
  const __m512 inv = _mm512_set1_ps(1.f / hsum(sum));
  for (int64_t j = 0; j < n; j += 16) {
    const __mmask16 k = tail_mask(n - j);
    _mm512_mask_storeu_ps(y + j, k, _mm512_mul_ps(_mm512_maskz_loadu_ps(k, y + j), inv));
  }
}

void softmax_backward_row_avx512(const float* y, const float* dy, int64_t n, float* dx) {
  // y, dy, dx: (n). dot = Σ y·dy, then dx += y·(dy − dot).
  __m512 acc = _mm512_setzero_ps();
  for (int64_t j = 0; j < n; j += 16) {
    const __mmask16 k = tail_mask(n - j);
    acc = _mm512_fmadd_ps(_mm512_maskz_loadu_ps(k, y + j), _mm512_maskz_loadu_ps(k, dy + j), acc);
  }
  const __m512 dot = _mm512_set1_ps(hsum(acc));
  for (int64_t j = 0; j < n; j += 16) {
    const __mmask16 k = tail_mask(n - j);
    const __m512 yv = _mm512_maskz_loadu_ps(k, y + j);
    const __m512 g = _mm512_sub_ps(_mm512_maskz_loadu_ps(k, dy + j), dot);
    _mm512_mask_storeu_ps(dx + j, k, _mm512_fmadd_ps(yv, g, _mm512_maskz_loadu_ps(k, dx + j)));
  }
}

}  // namespace stacom
