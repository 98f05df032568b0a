// kernels/ops/reference/softmax_ref.h — naive numerically stable softmax over the last dimension
// (F.softmax(x, dim=-1)), templated on the scalar type for gradient checks in double. The optimised
// float32 kernels are in kernels/ops/softmax.h.
//
//   y_j = exp(x_j − m) / Σ_k exp(x_k − m),  m = max_k x_k
//
// −inf entries (masked logits) give exactly 0. A row that is −inf everywhere has no defined softmax
// (torch returns NaN); the reference returns NaN too and callers must not produce such rows.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

namespace stacom {

// x, y: (rows, n).
template <class T>
void softmax_forward_ref(const T* x, int64_t rows, int64_t n, T* y) {
  for (int64_t i = 0; i < rows; ++i) {
    const T* xr = x + i * n;
    T* yr = y + i * n;
    T m = -std::numeric_limits<T>::infinity();
    for (int64_t j = 0; j < n; ++j) m = xr[j] > m ? xr[j] : m;
    if (m == -std::numeric_limits<T>::infinity()) {
      for (int64_t j = 0; j < n; ++j) yr[j] = std::numeric_limits<T>::quiet_NaN();
      continue;
    }
    T sum = 0;
    for (int64_t j = 0; j < n; ++j) {
      yr[j] = std::exp(xr[j] - m);
      sum += yr[j];
    }
    for (int64_t j = 0; j < n; ++j) yr[j] /= sum;
  }
}

// Inverts y = exp(x − m)/Σexp(x − m) (m cancels):  dx_j += y_j·(dy_j − Σ_k y_k·dy_k). ADDS into dx.
// y: the forward's output; dy, dx: (rows, n).
template <class T>
void softmax_backward_ref(const T* y, const T* dy, int64_t rows, int64_t n, T* dx) {
  for (int64_t i = 0; i < rows; ++i) {
    const T* yr = y + i * n;
    const T* dyr = dy + i * n;
    T dot = 0;
    for (int64_t j = 0; j < n; ++j) dot += yr[j] * dyr[j];
    for (int64_t j = 0; j < n; ++j) dx[i * n + j] += yr[j] * (dyr[j] - dot);
  }
}

}  // namespace stacom
