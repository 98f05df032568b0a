// kernels/ops/softmax_avx2.cpp — AVX2+FMA softmax rows (compiled with -mavx2 -mfma only; reached
// through the dispatch in softmax.cpp on CPUs without AVX-512), with the vector exp of
// kernels/ops/simd_avx2.h on x − max ≤ 0: its flush to 0 below −87.33 loses under 1.2e-38 against a row
// sum ≥ 1, which is invisible.
#include <limits>

#include "kernels/ops/simd_avx2.h"
#include "kernels/ops/softmax.h"

namespace stacom {

using namespace simd_avx2;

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
    const __m256 e =
        _mm256_and_ps(_mm256_castsi256_ps(k), exp_nonpositive(_mm256_sub_ps(_mm256_maskload_ps(x + j, k), vm)));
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

void softmax_columns_avx2(float* x, int64_t ld, int64_t rows, int64_t cols, bool zero_logit, float* inv_sum,
                          float* zero_e) {
  // As softmax_columns_avx512, in 8-column strips.
  const __m256 start = _mm256_set1_ps(zero_logit ? 0.f : -std::numeric_limits<float>::infinity());
  for (int64_t c0 = 0; c0 < ld; c0 += 8) {
    const __m256 live = _mm256_castsi256_ps(tail_mask(cols > c0 ? cols - c0 : 0));
    float* strip = x + c0;
    __m256 m[4] = {start, start, start, start};
    int64_t r = 0;
    for (; r + 4 <= rows; r += 4)
      for (int u = 0; u < 4; ++u) m[u] = _mm256_max_ps(m[u], _mm256_loadu_ps(strip + (r + u) * ld));
    for (; r < rows; ++r) m[0] = _mm256_max_ps(m[0], _mm256_loadu_ps(strip + r * ld));
    const __m256 vm = _mm256_max_ps(_mm256_max_ps(m[0], m[1]), _mm256_max_ps(m[2], m[3]));
    __m256 sum[4] = {_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps()};
    const auto step = [&](int64_t row, int u) {
      float* p = strip + row * ld;
      const __m256 e = _mm256_and_ps(live, exp_nonpositive(_mm256_sub_ps(_mm256_loadu_ps(p), vm)));
      sum[u] = _mm256_add_ps(sum[u], e);
      _mm256_storeu_ps(p, e);
    };
    for (r = 0; r + 4 <= rows; r += 4)
      for (int u = 0; u < 4; ++u) step(r + u, u);
    for (; r < rows; ++r) step(r, 0);
    const __m256 e0 = zero_logit ? exp_nonpositive(_mm256_sub_ps(_mm256_setzero_ps(), vm)) : _mm256_setzero_ps();
    const __m256 total = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(sum[0], sum[1]), _mm256_add_ps(sum[2], sum[3])), e0);
    _mm256_storeu_ps(inv_sum + c0, _mm256_and_ps(live, _mm256_div_ps(_mm256_set1_ps(1.f), total)));
    _mm256_storeu_ps(zero_e + c0, _mm256_and_ps(live, e0));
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
