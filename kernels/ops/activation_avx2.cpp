// kernels/ops/activation_avx2.cpp — GELU (erf form), SiLU and sigmoid, forward and backward, 8 floats per step
// (compiled with -mavx2 -mfma; called only when active_isa() allows AVX2). Same math as
// activation_avx512.cpp (A&S 7.1.26 for erfc, the exp of kernels/ops/simd_avx2.h); see the comment there.
#include "kernels/ops/activation.h"
#include "kernels/ops/simd_avx2.h"

namespace stacom {

namespace {

using namespace simd_avx2;

constexpr float kSqrt1_2 = 0.70710678118654752440f;
constexpr float kInvSqrt2Pi = 0.39894228040143267794f;
constexpr float kP = 0.3275911f, kA1 = 0.254829592f, kA2 = -0.284496736f, kA3 = 1.421413741f, kA4 = -1.453152027f,
                kA5 = 1.061405429f;

inline void normal_cdf(__m256 x, __m256& cdf, __m256& gauss) {
  const __m256 sign_mask = _mm256_set1_ps(-0.0f);
  const __m256 a = _mm256_andnot_ps(sign_mask, _mm256_mul_ps(x, _mm256_set1_ps(kSqrt1_2)));
  const __m256 t = _mm256_div_ps(_mm256_set1_ps(1.0f), _mm256_fmadd_ps(_mm256_set1_ps(kP), a, _mm256_set1_ps(1.0f)));
  __m256 poly = _mm256_set1_ps(kA5);
  poly = _mm256_fmadd_ps(poly, t, _mm256_set1_ps(kA4));
  poly = _mm256_fmadd_ps(poly, t, _mm256_set1_ps(kA3));
  poly = _mm256_fmadd_ps(poly, t, _mm256_set1_ps(kA2));
  poly = _mm256_fmadd_ps(poly, t, _mm256_set1_ps(kA1));
  poly = _mm256_mul_ps(poly, t);
  gauss = exp_nonpositive(_mm256_sub_ps(_mm256_setzero_ps(), _mm256_mul_ps(a, a)));
  const __m256 half_erfc = _mm256_mul_ps(_mm256_mul_ps(poly, gauss), _mm256_set1_ps(0.5f));
  const __m256 nonneg = _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_GE_OQ);
  cdf = _mm256_blendv_ps(half_erfc, _mm256_sub_ps(_mm256_set1_ps(1.0f), half_erfc), nonneg);
}

// σ(x) through e = e^(−|x|) ≤ 1: 1/(1 + e) for x ≥ 0, e/(1 + e) below.
inline __m256 sigmoid(__m256 x) {
  const __m256 sign_mask = _mm256_set1_ps(-0.0f);
  const __m256 e = exp_nonpositive(_mm256_or_ps(x, sign_mask));  // −|x|
  const __m256 inv = _mm256_div_ps(_mm256_set1_ps(1.0f), _mm256_add_ps(_mm256_set1_ps(1.0f), e));
  const __m256 negative = _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_LT_OQ);
  return _mm256_blendv_ps(inv, _mm256_mul_ps(e, inv), negative);
}

inline __m256 forward_lanes(Activation act, __m256 v) {
  __m256 cdf, gauss;
  switch (act) {
    case Activation::GeluErf:
      normal_cdf(v, cdf, gauss);
      return _mm256_mul_ps(v, cdf);  // y = x·Φ(x)
    case Activation::Silu:
      return _mm256_mul_ps(v, sigmoid(v));  // y = x·σ(x)
    case Activation::Sigmoid:
      return sigmoid(v);
    default:
      break;
  }
  return _mm256_setzero_ps();
}

inline __m256 derivative_lanes(Activation act, __m256 v) {
  const __m256 one = _mm256_set1_ps(1.0f);
  switch (act) {
    case Activation::GeluErf: {  // inverts y = x·Φ(x): Φ(x) + x·φ(x)
      __m256 cdf, gauss;
      normal_cdf(v, cdf, gauss);
      return _mm256_fmadd_ps(v, _mm256_mul_ps(gauss, _mm256_set1_ps(kInvSqrt2Pi)), cdf);
    }
    case Activation::Silu: {  // inverts y = x·σ(x): σ·(1 + x·(1 − σ))
      const __m256 s = sigmoid(v);
      return _mm256_mul_ps(s, _mm256_fmadd_ps(v, _mm256_sub_ps(one, s), one));
    }
    case Activation::Sigmoid: {  // inverts y = σ(x): σ(1 − σ)
      const __m256 s = sigmoid(v);
      return _mm256_mul_ps(s, _mm256_sub_ps(one, s));
    }
    default:
      break;
  }
  return _mm256_setzero_ps();
}

// Full 8-float blocks straight from memory; the tail through an 8-float buffer so it runs the same
// arithmetic as full vectors (identical bits whatever the chunking).
template <class F>
inline void for_each_block(int64_t n, F&& body) {
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) body(i, 8);
  if (i < n) body(i, n - i);
}

// The loops are instantiated per activation so the switch in *_lanes folds away.
template <Activation A>
void forward_loop(const float* x, int64_t n, float* y) {
  for_each_block(n, [&](int64_t i, int64_t len) {
    alignas(32) float xb[8] = {0, 0, 0, 0, 0, 0, 0, 0}, yb[8];
    const float* xp = x + i;
    if (len < 8) {
      for (int64_t k = 0; k < len; ++k) xb[k] = x[i + k];
      xp = xb;
    }
    const __m256 out = forward_lanes(A, _mm256_loadu_ps(xp));
    if (len == 8) {
      _mm256_storeu_ps(y + i, out);
    } else {
      _mm256_store_ps(yb, out);
      for (int64_t k = 0; k < len; ++k) y[i + k] = yb[k];
    }
  });
}

template <Activation A>
void backward_loop(const float* x, const float* dy, int64_t n, float* dx) {
  for_each_block(n, [&](int64_t i, int64_t len) {
    alignas(32) float xb[8] = {0, 0, 0, 0, 0, 0, 0, 0}, gb[8] = {0, 0, 0, 0, 0, 0, 0, 0},
                      db[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    const float *xp = x + i, *gp = dy + i, *dp = dx + i;
    if (len < 8) {
      for (int64_t k = 0; k < len; ++k) xb[k] = x[i + k], gb[k] = dy[i + k], db[k] = dx[i + k];
      xp = xb, gp = gb, dp = db;
    }
    const __m256 deriv = derivative_lanes(A, _mm256_loadu_ps(xp));
    const __m256 acc = _mm256_fmadd_ps(_mm256_loadu_ps(gp), deriv, _mm256_loadu_ps(dp));  // dx += dy·f'(x)
    if (len == 8) {
      _mm256_storeu_ps(dx + i, acc);
    } else {
      _mm256_store_ps(db, acc);
      for (int64_t k = 0; k < len; ++k) dx[i + k] = db[k];
    }
  });
}

}  // namespace

void activation_forward_f32_avx2(Activation act, const float* x, int64_t n, float* y) {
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

void activation_backward_f32_avx2(Activation act, const float* x, const float* dy, int64_t n, float* dx) {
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
