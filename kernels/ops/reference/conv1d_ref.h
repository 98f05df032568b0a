// kernels/ops/reference/conv1d_ref.h — naive 1-D convolution and its input gradient, templated on
// the scalar type (reference for kernels/ops/conv1d.h): one output element at a time.
#pragma once

#include <cstdint>

#include "kernels/ops/conv1d.h"

namespace stacom::ref {

// x: (N, Cin, L), w: (Cout, Cin, k), b: (Cout) or nullptr → y: (N, Cout, Lout)
template <class T>
void conv1d_forward_ref(const Conv1dShape& s, const T* x, const T* w, const T* b, T* y) {
  const int64_t lout = s.out_len();
  for (int64_t n = 0; n < s.N; ++n)
    for (int64_t co = 0; co < s.Cout; ++co)
      for (int64_t l = 0; l < lout; ++l) {
        T acc = 0;
        for (int64_t ci = 0; ci < s.Cin; ++ci)
          for (int64_t j = 0; j < s.k; ++j) {
            const int64_t pos = l * s.stride - s.padding + j * s.dilation;
            if (pos >= 0 && pos < s.L) acc += w[(co * s.Cin + ci) * s.k + j] * x[(n * s.Cin + ci) * s.L + pos];
          }
        y[(n * s.Cout + co) * lout + l] = acc + (b ? b[co] : T(0));
      }
}

template <class T>
void conv1d_backward_input_ref(const Conv1dShape& s, const T* dy, const T* w, T* dx) {
  const int64_t lout = s.out_len();
  for (int64_t n = 0; n < s.N; ++n)
    for (int64_t co = 0; co < s.Cout; ++co)
      for (int64_t l = 0; l < lout; ++l)
        for (int64_t ci = 0; ci < s.Cin; ++ci)
          for (int64_t j = 0; j < s.k; ++j) {
            const int64_t pos = l * s.stride - s.padding + j * s.dilation;
            if (pos >= 0 && pos < s.L)
              dx[(n * s.Cin + ci) * s.L + pos] += w[(co * s.Cin + ci) * s.k + j] * dy[(n * s.Cout + co) * lout + l];
          }
}

}  // namespace stacom::ref
