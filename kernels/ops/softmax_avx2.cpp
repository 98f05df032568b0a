// kernels/ops/softmax_avx2.cpp — AVX2+FMA softmax rows (compiled with -mavx2 -mfma only; reached
// through the dispatch in softmax.cpp on CPUs without AVX-512), with a vector exp.
//
// exp(x), x ≤ 0 after the max is subtracted: the Cody–Waite reduction and Cephes expf polynomial of
// softmax_avx512.cpp, with 2ⁿ built from its exponent bits ((n + 127) << 23) since AVX2 has no
// vscalefps. That needs n ≥ −126, so inputs below −87.33 (e^x subnormal or 0 there) give 0: against
// a row sum ≥ 1 a value under 1.2e-38 is invisible. The clamp is max(lo, x) so a NaN x stays NaN.
// GCC 12 reports a false "(may be) used uninitialized" inside its intrinsics headers (the
// _mm256_undefined_ps() idiom) where intrinsics are inlined; silenced for those headers only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <limits>

#include "kernels/ops/softmax.h"

namespace stacom {

namespace {

// Lanes [0, remaining) set, for maskload/maskstore.
__m256i tail_mask(int64_t remaining) {
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(int(remaining < 8 ? remaining : 8)), lane);
}

float hsum(__m256 v) {
  const __m128 s4 = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
  return _mm_cvtss_f32(_mm_add_ss(s2, _mm_shuffle_ps(s2, s2, 1)));
}

float hmax(__m256 v) {
  const __m128 m4 = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 m2 = _mm_max_ps(m4, _mm_movehl_ps(m4, m4));
  return _mm_cvtss_f32(_mm_max_ss(m2, _mm_shuffle_ps(m2, m2, 1)));
}

__m256 exp_nonpositive(__m256 x) {
  const __m256 lo = _mm256_set1_ps(-87.33654f);
  const __m256 underflow = _mm256_cmp_ps(x, lo, _CMP_LT_OQ);  // false for NaN
  x = _mm256_max_ps(lo, x);                                   // MAXPS returns its second operand on NaN
  const __m256 n = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)),
                                   _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m256 r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693359375f), x);
  r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.12194440e-4f), r);
  __m256 p = _mm256_set1_ps(1.9875691500e-4f);
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.3981999507e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(8.3334519073e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(4.1665795894e-2f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.6666665459e-1f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(5.0000001201e-1f));
  p = _mm256_fmadd_ps(p, _mm256_mul_ps(r, r), _mm256_add_ps(r, _mm256_set1_ps(1.f)));
  // 2ⁿ, n ∈ [−126, 0]: the float with exponent field n + 127 and a zero mantissa.
  const __m256i bits = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_andnot_ps(underflow, _mm256_mul_ps(p, _mm256_castsi256_ps(bits)));
}

}  // namespace

void softmax_row_avx2(const float* x, int64_t n, float* y) {
  // x, y: (n). Sweep 1: the row max (tail lanes read −inf).
  const __m256 neg_inf = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
  __m256 vmax = neg_inf, nan_seen = _mm256_setzero_ps();
  for (int64_t j = 0; j < n; j += 8) {
    const __m256i k = tail_mask(n - j);
    const __m256 v = _mm256_blendv_ps(neg_inf, _mm256_maskload_ps(x + j, k), _mm256_castsi256_ps(k));
    nan_seen = _mm256_or_ps(nan_seen, _mm256_cmp_ps(v, v, _CMP_UNORD_Q));
    vmax = _mm256_max_ps(vmax, v);
  }
  const float m = hmax(vmax);
  if (_mm256_movemask_ps(nan_seen) || m == -std::numeric_limits<float>::infinity()) {  // as torch: NaN row
    for (int64_t j = 0; j < n; ++j) y[j] = std::numeric_limits<float>::quiet_NaN();
    return;
  }
  // Sweep 2: e = exp(x − m) into y, and Σe (masked-off lanes add 0).
  const __m256 vm = _mm256_set1_ps(m);
  __m256 sum = _mm256_setzero_ps();
  for (int64_t j = 0; j < n; j += 8) {
    const __m256i k = tail_mask(n - j);
    const __m256 e = _mm256_and_ps(_mm256_castsi256_ps(k),
                                   exp_nonpositive(_mm256_sub_ps(_mm256_maskload_ps(x + j, k), vm)));
    sum = _mm256_add_ps(sum, e);
    _mm256_maskstore_ps(y + j, k, e);
  }
  // Sweep 3: normalise.
  const __m256 inv = _mm256_set1_ps(1.f / hsum(sum));
  for (int64_t j = 0; j < n; j += 8) {
    const __m256i k = tail_mask(n - j);
    _mm256_maskstore_ps(y + j, k, _mm256_mul_ps(_mm256_maskload_ps(y + j, k), inv));
  }
}

void softmax_backward_row_avx2(const float* y, const float* dy, int64_t n, float* dx) {
  // y, dy, dx: (n). dot = Σ y·dy, then dx += y·(dy − dot).
  __m256 acc = _mm256_setzero_ps();
  for (int64_t j = 0; j < n; j += 8) {
    const __m256i k = tail_mask(n - j);
    acc = _mm256_fmadd_ps(_mm256_maskload_ps(y + j, k), _mm256_maskload_ps(dy + j, k), acc);
  }
  const __m256 dot = _mm256_set1_ps(hsum(acc));
  for (int64_t j = 0; j < n; j += 8) {
    const __m256i k = tail_mask(n - j);
    const __m256 g = _mm256_sub_ps(_mm256_maskload_ps(dy + j, k), dot);
    _mm256_maskstore_ps(dx + j, k, _mm256_fmadd_ps(_mm256_maskload_ps(y + j, k), g, _mm256_maskload_ps(dx + j, k)));
  }
}

}  // namespace stacom
