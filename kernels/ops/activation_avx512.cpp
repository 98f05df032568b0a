// kernels/ops/activation_avx512.cpp — GELU (erf form) forward and backward, 16 floats per step
// (compiled with -mavx512f...; called only when active_isa() allows AVX-512).
//
// erf has no instruction: Φ(x) = ½(1 + erf(x/√2)) is evaluated through erfc(a), a = |x|/√2, with
// Abramowitz & Stegun 7.1.26 (Handbook of Mathematical Functions, 1964):
//   erfc(a) ≈ t·(a1 + t·(a2 + t·(a3 + t·(a4 + t·a5))))·e^(−a²),  t = 1/(1 + p·a),  |error| ≤ 1.5e-7,
// the same family of approximation PyTorch's vectorised CPU erf uses. Φ(x) = 1 − ½erfc(a) for
// x ≥ 0 and ½erfc(a) for x < 0, so the negative side has no cancellation. e^(−a²) = e^(−x²/2) is
// also the Gaussian density's exponential, shared by the backward.
// exp: Cody–Waite range reduction e^r·2^n with the Cephes expf polynomial (≈1 ulp on the
// reduced range), 2^n applied with vscalefps.
// GCC 12 reports a false "may be used uninitialized" inside avx512fintrin.h (its
// _mm512_undefined_ps() idiom) when intrinsics are inlined; silence it for that header only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include "kernels/ops/activation.h"

namespace stacom {

namespace {

constexpr float kSqrt1_2 = 0.70710678118654752440f;
constexpr float kInvSqrt2Pi = 0.39894228040143267794f;
// A&S 7.1.26
constexpr float kP = 0.3275911f, kA1 = 0.254829592f, kA2 = -0.284496736f, kA3 = 1.421413741f,
                kA4 = -1.453152027f, kA5 = 1.061405429f;

// e^x for x ≤ 0 (arguments below −87 give e^−87, harmless here: the result multiplies terms ≤ 1).
inline __m512 exp_nonpositive(__m512 x) {
  x = _mm512_max_ps(x, _mm512_set1_ps(-87.0f));
  const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693359375f), x);  // ln 2 split in two (Cephes C1, C2)
  r = _mm512_fnmadd_ps(n, _mm512_set1_ps(-2.12194440e-4f), r);
  __m512 p = _mm512_set1_ps(1.9875691500e-4f);
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.3981999507e-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(8.3334519073e-3f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(4.1665795894e-2f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.6666665459e-1f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(5.0000001201e-1f));
  const __m512 r2 = _mm512_mul_ps(r, r);
  p = _mm512_fmadd_ps(p, r2, _mm512_add_ps(r, _mm512_set1_ps(1.0f)));
  return _mm512_scalef_ps(p, n);
}

// Φ(x) and e^(−x²/2) for 16 lanes.
inline void normal_cdf(__m512 x, __m512& cdf, __m512& gauss) {
  const __m512 a = _mm512_abs_ps(_mm512_mul_ps(x, _mm512_set1_ps(kSqrt1_2)));
  const __m512 t = _mm512_div_ps(_mm512_set1_ps(1.0f), _mm512_fmadd_ps(_mm512_set1_ps(kP), a, _mm512_set1_ps(1.0f)));
  __m512 poly = _mm512_set1_ps(kA5);
  poly = _mm512_fmadd_ps(poly, t, _mm512_set1_ps(kA4));
  poly = _mm512_fmadd_ps(poly, t, _mm512_set1_ps(kA3));
  poly = _mm512_fmadd_ps(poly, t, _mm512_set1_ps(kA2));
  poly = _mm512_fmadd_ps(poly, t, _mm512_set1_ps(kA1));
  poly = _mm512_mul_ps(poly, t);
  gauss = exp_nonpositive(_mm512_sub_ps(_mm512_setzero_ps(), _mm512_mul_ps(a, a)));
  const __m512 half_erfc = _mm512_mul_ps(_mm512_mul_ps(poly, gauss), _mm512_set1_ps(0.5f));
  const __mmask16 nonneg = _mm512_cmp_ps_mask(x, _mm512_setzero_ps(), _CMP_GE_OQ);
  cdf = _mm512_mask_sub_ps(half_erfc, nonneg, _mm512_set1_ps(1.0f), half_erfc);
}

}  // namespace

void gelu_erf_forward_f32_avx512(const float* x, int64_t n, float* y) {
  for (int64_t i = 0; i < n; i += 16) {
    // The tail uses the same arithmetic on masked lanes, so every element gets identical bits.
    const __mmask16 m = n - i >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << (n - i)) - 1u);
    const __m512 v = _mm512_maskz_loadu_ps(m, x + i);
    __m512 cdf, gauss;
    normal_cdf(v, cdf, gauss);
    _mm512_mask_storeu_ps(y + i, m, _mm512_mul_ps(v, cdf));  // y = x·Φ(x)
  }
}

void gelu_erf_backward_f32_avx512(const float* x, const float* dy, int64_t n, float* dx) {
  for (int64_t i = 0; i < n; i += 16) {
    const __mmask16 m = n - i >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << (n - i)) - 1u);
    const __m512 v = _mm512_maskz_loadu_ps(m, x + i);
    __m512 cdf, gauss;
    normal_cdf(v, cdf, gauss);
    // Inverts y = x·Φ(x): dy/dx = Φ(x) + x·φ(x), φ(x) = e^(−x²/2)/√(2π).
    const __m512 deriv = _mm512_fmadd_ps(v, _mm512_mul_ps(gauss, _mm512_set1_ps(kInvSqrt2Pi)), cdf);
    const __m512 acc = _mm512_fmadd_ps(_mm512_maskz_loadu_ps(m, dy + i), deriv, _mm512_maskz_loadu_ps(m, dx + i));
    _mm512_mask_storeu_ps(dx + i, m, acc);
  }
}

}  // namespace stacom
