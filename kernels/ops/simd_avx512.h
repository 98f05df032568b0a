// kernels/ops/simd_avx512.h — the AVX-512 building blocks the row kernels share (layer norm, softmax,
// activations): masked tails, horizontal folds in a fixed order (so results do not depend on where a row
// starts), and a vector e^x for x ≤ 0. Include only from files compiled with -mavx512f (the *_avx512.cpp
// files); everything here has internal linkage so no inline function compiled for one ISA can be picked by
// the linker for a file compiled for another.
//
// exp(x), x ≤ 0: x = n·ln2 + r with n = round(x·log₂e) and |r| ≤ ln2/2 (ln2 split in two constants so that
// n·ln2 is exact, Cody–Waite), e^r by the degree-7 polynomial of Cephes' expf (S. L. Moshier, Cephes Math
// Library, expf.c: the coefficients below), then 2ⁿ applied with vscalefps, which also gives the subnormal
// results and 0 correctly. Inputs are clamped from below at −104 (e^−104 is below the smallest subnormal),
// which maps −inf to 0; the clamp is written max(lo, x) so that a NaN x stays NaN (MAXPS returns its second
// operand when one is NaN).
//
// GCC 12 reports a false "(may be) used uninitialized" inside avx512fintrin.h (its _mm512_undefined_ps()
// idiom) where intrinsics are inlined; silenced for that header only.
#pragma once

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <cstdint>

namespace stacom::simd_avx512 {
namespace {

// Lanes [0, remaining) set.
inline __mmask16 tail_mask(int64_t remaining) {
  return remaining >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << remaining) - 1u);
}

// Σ of the 16 lanes, folded 16 → 8 → 4 → 2 → 1 in a fixed tree order.
inline float hsum(__m512 v) {
  const __m256 lo = _mm512_castps512_ps256(v);
  const __m256 hi = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1));
  const __m256 s8 = _mm256_add_ps(lo, hi);
  const __m128 s4 = _mm_add_ps(_mm256_castps256_ps128(s8), _mm256_extractf128_ps(s8, 1));
  const __m128 s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
  return _mm_cvtss_f32(_mm_add_ss(s2, _mm_shuffle_ps(s2, s2, 1)));
}

// max of the 16 lanes, same fold order.
inline float hmax(__m512 v) {
  const __m256 lo = _mm512_castps512_ps256(v);
  const __m256 hi = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1));
  const __m256 m8 = _mm256_max_ps(lo, hi);
  const __m128 m4 = _mm_max_ps(_mm256_castps256_ps128(m8), _mm256_extractf128_ps(m8, 1));
  const __m128 m2 = _mm_max_ps(m4, _mm_movehl_ps(m4, m4));
  return _mm_cvtss_f32(_mm_max_ss(m2, _mm_shuffle_ps(m2, m2, 1)));
}

// e^x for x ≤ 0 (see the file comment).
inline __m512 exp_nonpositive(__m512 x) {
  x = _mm512_max_ps(_mm512_set1_ps(-104.f), x);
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
}  // namespace stacom::simd_avx512
