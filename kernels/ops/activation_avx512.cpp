// kernels/ops/activation_avx512.cpp — GELU (erf form), SiLU and sigmoid, forward and backward, 16 floats per step
// (compiled with -mavx512f...; called only when active_isa() allows AVX-512).
//
// erf has no instruction: Φ(x) = ½(1 + erf(x/√2)) is evaluated through erfc(a), a = |x|/√2, with
// Abramowitz & Stegun 7.1.26 (Handbook of Mathematical Functions, 1964):
//   erfc(a) ≈ t·(a1 + t·(a2 + t·(a3 + t·(a4 + t·a5))))·e^(−a²),  t = 1/(1 + p·a),  |error| ≤ 1.5e-7,
// the same family of approximation PyTorch's vectorised CPU erf uses. Φ(x) = 1 − ½erfc(a) for
// x ≥ 0 and ½erfc(a) for x < 0, so the negative side has no cancellation. e^(−a²) = e^(−x²/2) is
// also the Gaussian density's exponential, shared by the backward.
// exp: the Cody–Waite / Cephes expf vector exp of kernels/ops/simd_avx512.h; σ(x) uses it on −|x|.
#include "kernels/ops/activation.h"
#include "kernels/ops/simd_avx512.h"

namespace stacom {

namespace {

using namespace simd_avx512;

constexpr float kSqrt1_2 = 0.70710678118654752440f;
constexpr float kInvSqrt2Pi = 0.39894228040143267794f;
// A&S 7.1.26
constexpr float kP = 0.3275911f, kA1 = 0.254829592f, kA2 = -0.284496736f, kA3 = 1.421413741f, kA4 = -1.453152027f,
                kA5 = 1.061405429f;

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

// σ(x) = 1/(1 + e^(−x)) through e = e^(−|x|) ≤ 1 (no overflow): 1/(1 + e) for x ≥ 0, e/(1 + e) below.
inline __m512 sigmoid(__m512 x) {
  const __m512 e = exp_nonpositive(_mm512_sub_ps(_mm512_setzero_ps(), _mm512_abs_ps(x)));
  const __m512 inv = _mm512_div_ps(_mm512_set1_ps(1.0f), _mm512_add_ps(_mm512_set1_ps(1.0f), e));
  const __mmask16 negative = _mm512_cmp_ps_mask(x, _mm512_setzero_ps(), _CMP_LT_OQ);
  return _mm512_mask_mul_ps(inv, negative, e, inv);
}

// f(x) per lane for the forward.
inline __m512 forward_lanes(Activation act, __m512 v) {
  __m512 cdf, gauss;
  switch (act) {
    case Activation::GeluErf:
      normal_cdf(v, cdf, gauss);
      return _mm512_mul_ps(v, cdf);  // y = x·Φ(x)
    case Activation::Silu:
      return _mm512_mul_ps(v, sigmoid(v));  // y = x·σ(x)
    case Activation::Sigmoid:
      return sigmoid(v);
    default:
      break;
  }
  return _mm512_setzero_ps();
}

// f'(x) per lane for the backward.
inline __m512 derivative_lanes(Activation act, __m512 v) {
  const __m512 one = _mm512_set1_ps(1.0f);
  switch (act) {
    case Activation::GeluErf: {
      // Inverts y = x·Φ(x): dy/dx = Φ(x) + x·φ(x), φ(x) = e^(−x²/2)/√(2π).
      __m512 cdf, gauss;
      normal_cdf(v, cdf, gauss);
      return _mm512_fmadd_ps(v, _mm512_mul_ps(gauss, _mm512_set1_ps(kInvSqrt2Pi)), cdf);
    }
    case Activation::Silu: {
      // Inverts y = x·σ(x): dy/dx = σ(x)·(1 + x·(1 − σ(x))).
      const __m512 s = sigmoid(v);
      return _mm512_mul_ps(s, _mm512_fmadd_ps(v, _mm512_sub_ps(one, s), one));
    }
    case Activation::Sigmoid: {
      const __m512 s = sigmoid(v);  // inverts y = σ(x): σ(1 − σ)
      return _mm512_mul_ps(s, _mm512_sub_ps(one, s));
    }
    default:
      break;
  }
  return _mm512_setzero_ps();
}

// The loops are instantiated per activation so the switch in *_lanes folds away.
template <Activation A>
void forward_loop(const float* x, int64_t n, float* y) {
  for (int64_t i = 0; i < n; i += 16) {
    // The tail uses the same arithmetic on masked lanes, so every element gets identical bits.
    const __mmask16 m = tail_mask(n - i);
    _mm512_mask_storeu_ps(y + i, m, forward_lanes(A, _mm512_maskz_loadu_ps(m, x + i)));
  }
}

template <Activation A>
void backward_loop(const float* x, const float* dy, int64_t n, float* dx) {
  for (int64_t i = 0; i < n; i += 16) {
    const __mmask16 m = tail_mask(n - i);
    const __m512 deriv = derivative_lanes(A, _mm512_maskz_loadu_ps(m, x + i));
    const __m512 acc = _mm512_fmadd_ps(_mm512_maskz_loadu_ps(m, dy + i), deriv, _mm512_maskz_loadu_ps(m, dx + i));
    _mm512_mask_storeu_ps(dx + i, m, acc);  // dx += dy·f'(x)
  }
}

}  // namespace

void activation_forward_f32_avx512(Activation act, const float* x, int64_t n, float* y) {
  switch (act) {
    case Activation::GeluErf:
      return forward_loop<Activation::GeluErf>(x, n, y);
    case Activation::Silu:
      return forward_loop<Activation::Silu>(x, n, y);
    case Activation::Sigmoid:
      return forward_loop<Activation::Sigmoid>(x, n, y);
    default:
      return;  // no vector kernel: the caller runs the scalar loop
  }
}

void activation_backward_f32_avx512(Activation act, const float* x, const float* dy, int64_t n, float* dx) {
  switch (act) {
    case Activation::GeluErf:
      return backward_loop<Activation::GeluErf>(x, dy, n, dx);
    case Activation::Silu:
      return backward_loop<Activation::Silu>(x, dy, n, dx);
    case Activation::Sigmoid:
      return backward_loop<Activation::Sigmoid>(x, dy, n, dx);
    default:
      return;
  }
}

}  // namespace stacom
