// kernels/ops/reference/reduce_ref.h — naive sum / mean over a dimension, templated on the scalar
// type (reference for kernels/ops/reduce.h): one output at a time, j ascending, accumulating in double.
#pragma once

#include <cstdint>

namespace stacom::ref {

// x: (outer, n, inner) → y: (outer, inner)
template <class T>
void reduce_dim_forward_ref(const T* x, int64_t outer, int64_t n, int64_t inner, bool mean, T* y) {
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t i = 0; i < inner; ++i) {
      double acc = 0;
      for (int64_t j = 0; j < n; ++j) acc += double(x[(o * n + j) * inner + i]);
      y[o * inner + i] = T(mean ? acc / double(n) : acc);
    }
}

template <class T>
void reduce_dim_backward_ref(const T* dy, int64_t outer, int64_t n, int64_t inner, bool mean, T* dx) {
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t j = 0; j < n; ++j)
      for (int64_t i = 0; i < inner; ++i)
        dx[(o * n + j) * inner + i] += mean ? dy[o * inner + i] / T(n) : dy[o * inner + i];
}

}  // namespace stacom::ref
