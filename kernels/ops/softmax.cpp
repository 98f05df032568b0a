// kernels/ops/softmax.cpp — softmax dispatch over rows and the portable (baseline x86-64) row
// kernels. The AVX-512 and AVX2 row kernels are in softmax_avx512.cpp and softmax_avx2.cpp.
#include "kernels/ops/softmax.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "kernels/cpu.h"

namespace stacom {

namespace {

constexpr int kLanes = 8;

float fold(const float (&lane)[kLanes]) {
  return ((lane[0] + lane[4]) + (lane[1] + lane[5])) + ((lane[2] + lane[6]) + (lane[3] + lane[7]));
}

}  // namespace

void softmax_row_generic(const float* x, int64_t n, float* y) {
  // x, y: (n).
  float m = -std::numeric_limits<float>::infinity();
  bool has_nan = false;
  for (int64_t j = 0; j < n; ++j) {
    m = x[j] > m ? x[j] : m;
    has_nan = has_nan || std::isnan(x[j]);
  }
  if (has_nan || m == -std::numeric_limits<float>::infinity()) {
    for (int64_t j = 0; j < n; ++j) y[j] = std::numeric_limits<float>::quiet_NaN();
    return;
  }
  float lane[kLanes] = {};
  int64_t j = 0;
  for (; j + kLanes <= n; j += kLanes)
    for (int l = 0; l < kLanes; ++l) {
      y[j + l] = std::exp(x[j + l] - m);
      lane[l] += y[j + l];
    }
  float sum = fold(lane);
  for (; j < n; ++j) {
    y[j] = std::exp(x[j] - m);
    sum += y[j];
  }
  const float inv = 1.f / sum;
  for (j = 0; j < n; ++j) y[j] *= inv;
}

void softmax_backward_row_generic(const float* y, const float* dy, int64_t n, float* dx) {
  // y, dy, dx: (n).
  float lane[kLanes] = {};
  int64_t j = 0;
  for (; j + kLanes <= n; j += kLanes)
    for (int l = 0; l < kLanes; ++l) lane[l] += y[j + l] * dy[j + l];
  float dot = fold(lane);
  for (; j < n; ++j) dot += y[j] * dy[j];
  for (j = 0; j < n; ++j) dx[j] += y[j] * (dy[j] - dot);
}

void softmax_row_f32(const float* x, int64_t n, float* y) {
  const Isa isa = active_isa();
  if (isa >= Isa::Avx512)
    softmax_row_avx512(x, n, y);
  else if (isa >= Isa::Avx2)
    softmax_row_avx2(x, n, y);
  else
    softmax_row_generic(x, n, y);
}

void softmax_rows_f32(const float* x, int64_t ldx, int64_t rows, int64_t n, float* y, int64_t ldy) {
  if (active_isa() >= Isa::Avx512) {
    softmax_rows_avx512(x, ldx, rows, n, y, ldy);
    return;
  }
  for (int64_t i = 0; i < rows; ++i) softmax_row_f32(x + i * ldx, n, y + i * ldy);
}

void softmax_columns_generic(float* x, int64_t ld, int64_t rows, int64_t cols, bool zero_logit, float* inv_sum,
                             float* zero_e) {
  // x: (rows, ld). Row by row (the rows are contiguous), the running max in inv_sum and the sum in zero_e
  // until the end. A NaN never wins the comparison, but its exp below is NaN, and so is the sum.
  const float start = zero_logit ? 0.f : -std::numeric_limits<float>::infinity();
  for (int64_t c = 0; c < ld; ++c) inv_sum[c] = start;
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t c = 0; c < cols; ++c) inv_sum[c] = x[r * ld + c] > inv_sum[c] ? x[r * ld + c] : inv_sum[c];
  for (int64_t c = 0; c < ld; ++c) zero_e[c] = 0.f;
  for (int64_t r = 0; r < rows; ++r) {
    float* row = x + r * ld;
    for (int64_t c = 0; c < cols; ++c) {
      row[c] = std::exp(row[c] - inv_sum[c]);
      zero_e[c] += row[c];
    }
    for (int64_t c = cols; c < ld; ++c) row[c] = 0.f;
  }
  for (int64_t c = 0; c < ld; ++c) {
    if (c >= cols) {
      inv_sum[c] = zero_e[c] = 0.f;
      continue;
    }
    const float e0 = zero_logit ? std::exp(-inv_sum[c]) : 0.f;
    inv_sum[c] = 1.f / (zero_e[c] + e0);
    zero_e[c] = e0;
  }
}

void softmax_columns_f32(float* x, int64_t ld, int64_t rows, int64_t cols, bool zero_logit, float* inv_sum,
                         float* zero_e) {
  const Isa isa = active_isa();
  if (isa >= Isa::Avx512)
    softmax_columns_avx512(x, ld, rows, cols, zero_logit, inv_sum, zero_e);
  else if (isa >= Isa::Avx2)
    softmax_columns_avx2(x, ld, rows, cols, zero_logit, inv_sum, zero_e);
  else
    softmax_columns_generic(x, ld, rows, cols, zero_logit, inv_sum, zero_e);
}

void softmax_backward_row_f32(const float* y, const float* dy, int64_t n, float* dx) {
  const Isa isa = active_isa();
  if (isa >= Isa::Avx512)
    softmax_backward_row_avx512(y, dy, n, dx);
  else if (isa >= Isa::Avx2)
    softmax_backward_row_avx2(y, dy, n, dx);
  else
    softmax_backward_row_generic(y, dy, n, dx);
}

const char* softmax_variant() {
  const Isa isa = active_isa();
  return isa >= Isa::Avx512 ? "avx512" : isa >= Isa::Avx2 ? "avx2" : "generic";
}

void softmax_forward_f32(const float* x, int64_t rows, int64_t n, float* y) {
  if (rows < 0 || n <= 0) throw std::invalid_argument("softmax_forward_f32: need rows >= 0 and n > 0");
  // Groups of four rows (softmax_rows_f32 interleaves them; the same bits as row by row).
  const int64_t groups = (rows + 3) / 4;
#pragma omp parallel for schedule(static) if (rows * n >= 32768)
  for (int64_t g = 0; g < groups; ++g)
    softmax_rows_f32(x + 4 * g * n, n, std::min<int64_t>(4, rows - 4 * g), n, y + 4 * g * n, n);
}

void softmax_backward_f32(const float* y, const float* dy, int64_t rows, int64_t n, float* dx) {
  if (rows < 0 || n <= 0) throw std::invalid_argument("softmax_backward_f32: need rows >= 0 and n > 0");
#pragma omp parallel for schedule(static) if (rows * n >= 32768)
  for (int64_t i = 0; i < rows; ++i) softmax_backward_row_f32(y + i * n, dy + i * n, n, dx + i * n);
}

}  // namespace stacom
