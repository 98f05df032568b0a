// kernels/ops/reference/embedding_ref.h — the sinusoidal embeddings written as the formulas,
// templated on the scalar type (reference for kernels/ops/embedding.h; in double these are the exact
// functions the gradient checks differentiate).
#pragma once

#include <cmath>
#include <cstdint>

namespace stacom::ref {

// pe: (max_len, d)
template <class T>
void positional_encoding_ref(int64_t max_len, int64_t d, T* pe) {
  for (int64_t pos = 0; pos < max_len; ++pos)
    for (int64_t i = 0; i < d / 2; ++i) {
      const T div = std::exp(T(2 * i) * (-std::log(T(10000)) / T(d)));
      pe[pos * d + 2 * i] = std::sin(T(pos) * div);
      pe[pos * d + 2 * i + 1] = std::cos(T(pos) * div);
    }
}

// t: (n) → y: (n, dim)
template <class T>
void timestep_embedding_forward_ref(const T* t, int64_t n, int64_t dim, T* y) {
  const int64_t half = dim / 2;
  for (int64_t r = 0; r < n; ++r)
    for (int64_t i = 0; i < half; ++i) {
      const T f = std::exp(-T(i) * std::log(T(10000)) / T(half - 1));
      y[r * dim + i] = std::sin(t[r] * f);
      y[r * dim + half + i] = std::cos(t[r] * f);
    }
}

template <class T>
void timestep_embedding_backward_ref(const T* t, const T* dy, int64_t n, int64_t dim, T* dt) {
  const int64_t half = dim / 2;
  for (int64_t r = 0; r < n; ++r)
    for (int64_t i = 0; i < half; ++i) {
      const T f = std::exp(-T(i) * std::log(T(10000)) / T(half - 1));
      dt[r] += f * (dy[r * dim + i] * std::cos(t[r] * f) - dy[r * dim + half + i] * std::sin(t[r] * f));
    }
}

}  // namespace stacom::ref
