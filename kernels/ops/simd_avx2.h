// kernels/ops/simd_avx2.h — the AVX2+FMA building blocks the row kernels share (layer norm, softmax,
// activations): masked tails, horizontal folds in a fixed order, and a vector e^x for x ≤ 0. Include only
// from files compiled with -mavx2 -mfma (the *_avx2.cpp files); internal linkage, as simd_avx512.h says why.
//
// exp(x), x ≤ 0: the Cody–Waite reduction and Cephes expf polynomial of simd_avx512.h, with 2ⁿ built from
// its exponent bits ((n + 127) << 23) since AVX2 has no vscalefps. That needs n ≥ −126, so inputs below
// −87.33 (where e^x is subnormal or 0) give exactly 0: at most 1.2e-38 lost. The clamp is max(lo, x) so
// a NaN x stays NaN.
//
// GCC 12 reports a false "(may be) used uninitialized" inside its intrinsics headers (the
// _mm256_undefined_ps() idiom) where intrinsics are inlined; silenced for those headers only.
#pragma once

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <cstdint>

namespace stacom::simd_avx2 {
namespace {

// Lanes [0, remaining) set (all bits of a lane), for maskload/maskstore.
inline __m256i tail_mask(int64_t remaining) {
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(int(remaining < 8 ? remaining : 8)), lane);
}

// Σ of the 8 lanes, folded 8 → 4 → 2 → 1 in a fixed order.
inline float hsum(__m256 v) {
  const __m128 s4 = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
  return _mm_cvtss_f32(_mm_add_ss(s2, _mm_shuffle_ps(s2, s2, 1)));
}

// max of the 8 lanes, same fold order.
inline float hmax(__m256 v) {
  const __m128 m4 = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 m2 = _mm_max_ps(m4, _mm_movehl_ps(m4, m4));
  return _mm_cvtss_f32(_mm_max_ss(m2, _mm_shuffle_ps(m2, m2, 1)));
}

// e^x for x ≤ 0 (see the file comment).
inline __m256 exp_nonpositive(__m256 x) {
  const __m256 lo = _mm256_set1_ps(-87.33654f);
  const __m256 underflow = _mm256_cmp_ps(x, lo, _CMP_LT_OQ);  // false for NaN
  x = _mm256_max_ps(lo, x);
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
}  // namespace stacom::simd_avx2
