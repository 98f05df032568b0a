// kernels/ops/softmax_avx512.cpp — AVX-512 softmax rows (compiled with -mavx512f only; reached
// through the dispatch in softmax.cpp), with the vector exp of kernels/ops/simd_avx512.h on x − max ≤ 0
// (−inf maps to 0, a NaN stays NaN).
#include <limits>

#include "kernels/ops/simd_avx512.h"
#include "kernels/ops/softmax.h"

namespace stacom {

using namespace simd_avx512;

namespace {

// Softmax of R rows (row r at x + r·ldx, y + r·ldy), the rows interleaved within each sweep and each
// row's sweeps and sums in one fixed order, so every row gets the bits it gets alone (R = 1). Sweep 1:
// the row max (tail lanes read −inf); sweep 2: e = exp(x − m) into y and Σe (masked-off lanes add 0);
// sweep 3: normalise. A row with a NaN or no finite logit is a NaN row, as torch gives; a group with
// such a row is redone row by row.
template <int R>
void softmax_row_group(const float* x, int64_t ldx, int64_t n, float* y, int64_t ldy) {
  const __m512 neg_inf = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
  __m512 vmax[R];
  __mmask16 nan_seen[R];
  for (int r = 0; r < R; ++r) vmax[r] = neg_inf, nan_seen[r] = 0;
  for (int64_t j = 0; j < n; j += 16) {
    const __mmask16 k = tail_mask(n - j);
    for (int r = 0; r < R; ++r) {
      const __m512 v = _mm512_mask_loadu_ps(neg_inf, k, x + r * ldx + j);
      nan_seen[r] |= _mm512_cmp_ps_mask(v, v, _CMP_UNORD_Q);
      vmax[r] = _mm512_max_ps(vmax[r], v);
    }
  }
  __m512 vm[R], sum[R];
  bool special = false;
  for (int r = 0; r < R; ++r) {
    const float m = hmax(vmax[r]);
    special |= nan_seen[r] != 0 || m == -std::numeric_limits<float>::infinity();
    vm[r] = _mm512_set1_ps(m);
    sum[r] = _mm512_setzero_ps();
  }
  if (special) {
    if constexpr (R == 1) {
      for (int64_t j = 0; j < n; ++j) y[j] = std::numeric_limits<float>::quiet_NaN();
    } else {
      for (int r = 0; r < R; ++r) softmax_row_group<1>(x + r * ldx, 0, n, y + r * ldy, 0);
    }
    return;
  }
  for (int64_t j = 0; j < n; j += 16) {
    const __mmask16 k = tail_mask(n - j);
    for (int r = 0; r < R; ++r) {
      const __m512 e =
          _mm512_maskz_mov_ps(k, exp_nonpositive(_mm512_sub_ps(_mm512_maskz_loadu_ps(k, x + r * ldx + j), vm[r])));
      sum[r] = _mm512_add_ps(sum[r], e);
      _mm512_mask_storeu_ps(y + r * ldy + j, k, e);
    }
  }
  __m512 inv[R];
  for (int r = 0; r < R; ++r) inv[r] = _mm512_set1_ps(1.f / hsum(sum[r]));
  for (int64_t j = 0; j < n; j += 16) {
    const __mmask16 k = tail_mask(n - j);
    for (int r = 0; r < R; ++r)
      _mm512_mask_storeu_ps(y + r * ldy + j, k, _mm512_mul_ps(_mm512_maskz_loadu_ps(k, y + r * ldy + j), inv[r]));
  }
}

}  // namespace

void softmax_row_avx512(const float* x, int64_t n, float* y) { softmax_row_group<1>(x, 0, n, y, 0); }

void softmax_rows_avx512(const float* x, int64_t ldx, int64_t rows, int64_t n, float* y, int64_t ldy) {
  int64_t i = 0;
  for (; i + 4 <= rows; i += 4) softmax_row_group<4>(x + i * ldx, ldx, n, y + i * ldy, ldy);
  for (; i < rows; ++i) softmax_row_avx512(x + i * ldx, n, y + i * ldy);
}

void softmax_columns_avx512(float* x, int64_t ld, int64_t rows, int64_t cols, bool zero_logit, float* inv_sum,
                            float* zero_e) {
  // x: (rows, ld), one 16-column strip at a time. Sweep 1: the strip's max over the rows (four partial
  // maxima, rows r % 4: max is exact, so their order does not matter); a NaN may lose here, but its exp
  // in sweep 2 is NaN and so is the sum. Sweep 2: e = exp(x − m) in place and Σe in four partial sums
  // (rows r % 4), folded in one fixed order. Lanes ≥ cols become 0.
  const __m512 start = _mm512_set1_ps(zero_logit ? 0.f : -std::numeric_limits<float>::infinity());
  for (int64_t c0 = 0; c0 < ld; c0 += 16) {
    const __mmask16 live = cols > c0 ? tail_mask(cols - c0) : __mmask16(0);
    float* strip = x + c0;
    __m512 m[4] = {start, start, start, start};
    int64_t r = 0;
    for (; r + 4 <= rows; r += 4)
      for (int u = 0; u < 4; ++u) m[u] = _mm512_max_ps(m[u], _mm512_load_ps(strip + (r + u) * ld));
    for (; r < rows; ++r) m[0] = _mm512_max_ps(m[0], _mm512_load_ps(strip + r * ld));
    const __m512 vm = _mm512_max_ps(_mm512_max_ps(m[0], m[1]), _mm512_max_ps(m[2], m[3]));
    __m512 sum[4] = {_mm512_setzero_ps(), _mm512_setzero_ps(), _mm512_setzero_ps(), _mm512_setzero_ps()};
    const auto step = [&](int64_t row, int u) {
      float* p = strip + row * ld;
      const __m512 e = _mm512_maskz_mov_ps(live, exp_nonpositive(_mm512_sub_ps(_mm512_load_ps(p), vm)));
      sum[u] = _mm512_add_ps(sum[u], e);
      _mm512_store_ps(p, e);
    };
    for (r = 0; r + 4 <= rows; r += 4)
      for (int u = 0; u < 4; ++u) step(r + u, u);
    for (; r < rows; ++r) step(r, 0);
    const __m512 e0 = zero_logit ? exp_nonpositive(_mm512_sub_ps(_mm512_setzero_ps(), vm)) : _mm512_setzero_ps();
    const __m512 total = _mm512_add_ps(_mm512_add_ps(_mm512_add_ps(sum[0], sum[1]), _mm512_add_ps(sum[2], sum[3])), e0);
    _mm512_store_ps(inv_sum + c0, _mm512_maskz_div_ps(live, _mm512_set1_ps(1.f), total));
    _mm512_store_ps(zero_e + c0, _mm512_maskz_mov_ps(live, e0));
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
