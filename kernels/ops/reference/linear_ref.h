// kernels/ops/reference/linear_ref.h — naive linear layer y = x·Wᵀ + b and its input gradient,
// templated on the scalar type (the reference for kernels/ops/linear.h and for gradient checks).
#pragma once

#include <cstdint>

namespace stacom::ref {

// x: (rows, in), w: (out, in), b: (out) or nullptr → y: (rows, out)
template <class T>
void linear_forward_ref(const T* x, const T* w, const T* b, int64_t rows, int64_t in, int64_t out, T* y) {
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t o = 0; o < out; ++o) {
      T acc = 0;
      for (int64_t k = 0; k < in; ++k) acc += x[r * in + k] * w[o * in + k];
      y[r * out + o] = acc + (b ? b[o] : T(0));
    }
}

// dx (rows, in) += dy (rows, out) · w (out, in)
template <class T>
void linear_backward_input_ref(const T* dy, const T* w, int64_t rows, int64_t in, int64_t out, T* dx) {
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t k = 0; k < in; ++k) {
      T acc = 0;
      for (int64_t o = 0; o < out; ++o) acc += dy[r * out + o] * w[o * in + k];
      dx[r * in + k] += acc;
    }
}

}  // namespace stacom::ref
