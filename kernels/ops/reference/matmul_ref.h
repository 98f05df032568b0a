// kernels/ops/reference/matmul_ref.h — naive batched matmul and its input gradients, templated on
// the scalar type (reference for kernels/ops/matmul.h). Element access spelled out per Trans flag.
#pragma once

#include <cstdint>

#include "kernels/ops/matmul.h"

namespace stacom::ref {

template <class T>
inline T& elem(T* m, Trans t, int64_t rows_of_op, int64_t cols_of_op, int64_t r, int64_t c) {
  // op(m) has (rows_of_op, cols_of_op); m itself is stored transposed when t == Yes.
  return t == Trans::No ? m[r * cols_of_op + c] : m[c * rows_of_op + r];
}

// C: (batch, M, N) = op(A) (M, K) · op(B) (K, N)
template <class T>
void bmm_forward_ref(const BmmShape& s, const T* A, const T* B, T* C) {
  for (int64_t i = 0; i < s.batch; ++i) {
    T* a = const_cast<T*>(A + i * s.stride_a);
    T* b = const_cast<T*>(B + i * s.stride_b);
    for (int64_t m = 0; m < s.M; ++m)
      for (int64_t n = 0; n < s.N; ++n) {
        T acc = 0;
        for (int64_t k = 0; k < s.K; ++k) acc += elem(a, s.ta, s.M, s.K, m, k) * elem(b, s.tb, s.K, s.N, k, n);
        C[i * s.M * s.N + m * s.N + n] = acc;
      }
  }
}

// dA[m,k] += Σ_n dC[m,n]·op(B)[k,n];  dB[k,n] += Σ_m op(A)[m,k]·dC[m,n]  (in op coordinates)
template <class T>
void bmm_backward_ref(const BmmShape& s, const T* A, const T* B, const T* dC, T* dA, T* dB) {
  for (int64_t i = 0; i < s.batch; ++i) {
    T* a = const_cast<T*>(A + i * s.stride_a);
    T* b = const_cast<T*>(B + i * s.stride_b);
    const T* dc = dC + i * s.M * s.N;
    if (dA)
      for (int64_t m = 0; m < s.M; ++m)
        for (int64_t k = 0; k < s.K; ++k) {
          T acc = 0;
          for (int64_t n = 0; n < s.N; ++n) acc += dc[m * s.N + n] * elem(b, s.tb, s.K, s.N, k, n);
          elem(dA + i * s.stride_a, s.ta, s.M, s.K, m, k) += acc;
        }
    if (dB)
      for (int64_t k = 0; k < s.K; ++k)
        for (int64_t n = 0; n < s.N; ++n) {
          T acc = 0;
          for (int64_t m = 0; m < s.M; ++m) acc += elem(a, s.ta, s.M, s.K, m, k) * dc[m * s.N + n];
          elem(dB + i * s.stride_b, s.tb, s.K, s.N, k, n) += acc;
        }
  }
}

}  // namespace stacom::ref
