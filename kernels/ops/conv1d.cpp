// kernels/ops/conv1d.cpp — 1-D convolution (see conv1d.h).
#include "kernels/ops/conv1d.h"

#include "kernels/gemm.h"

namespace stacom {

void conv1d_forward_f32(const Conv1dShape& s, const float* x, const float* w, const float* bias, float* y) {
  const int64_t lout = s.out_len();
  if (s.is_pointwise()) {
    // y[n] (Cout, L) = W (Cout, Cin) · x[n] (Cin, L) (+ b per row)
    for (int64_t n = 0; n < s.N; ++n) {
      float* yn = y + n * s.Cout * lout;
      gemm_f32(Trans::No, Trans::No, s.Cout, lout, s.Cin, 1.f, w, s.Cin, x + n * s.Cin * s.L, s.L, 0.f, yn, lout);
      if (bias)
        for (int64_t co = 0; co < s.Cout; ++co)
          for (int64_t l = 0; l < lout; ++l) yn[co * lout + l] += bias[co];
    }
    return;
  }
#pragma omp parallel for schedule(static) if (s.N * s.Cout * lout * s.Cin * s.k >= (1 << 16))
  for (int64_t r = 0; r < s.N * s.Cout; ++r) {
    const int64_t n = r / s.Cout, co = r % s.Cout;
    float* yr = y + r * lout;  // yr: (Lout)
    const float b = bias ? bias[co] : 0.f;
    for (int64_t l = 0; l < lout; ++l) yr[l] = 0.f;
    // Terms added in (ci, j) order for every output, then the bias: a fixed order per element.
    for (int64_t ci = 0; ci < s.Cin; ++ci) {
      const float* xr = x + (n * s.Cin + ci) * s.L;  // xr: (L)
      for (int64_t j = 0; j < s.k; ++j) {
        const float wv = w[(co * s.Cin + ci) * s.k + j];
        const int64_t shift = j * s.dilation - s.padding;
        for (int64_t l = 0; l < lout; ++l) {
          const int64_t pos = l * s.stride + shift;
          if (pos >= 0 && pos < s.L) yr[l] += wv * xr[pos];
        }
      }
    }
    for (int64_t l = 0; l < lout; ++l) yr[l] += b;
  }
}

void conv1d_backward_input_f32(const Conv1dShape& s, const float* dy, const float* w, float* dx) {
  const int64_t lout = s.out_len();
  if (s.is_pointwise()) {
    // Inverts y[n] = W·x[n]:  dx[n] (Cin, L) += Wᵀ (Cin, Cout) · dy[n] (Cout, L)
    for (int64_t n = 0; n < s.N; ++n)
      gemm_f32(Trans::Yes, Trans::No, s.Cin, s.L, s.Cout, 1.f, w, s.Cin, dy + n * s.Cout * lout, lout, 1.f,
               dx + n * s.Cin * s.L, s.L);
    return;
  }
  // Inverts the direct loop: each input row (n, ci) is owned by one thread and gathers its terms
  // in (co, j, l) order.
#pragma omp parallel for schedule(static) if (s.N * s.Cout * lout * s.Cin * s.k >= (1 << 16))
  for (int64_t r = 0; r < s.N * s.Cin; ++r) {
    const int64_t n = r / s.Cin, ci = r % s.Cin;
    float* dxr = dx + r * s.L;  // dxr: (L)
    for (int64_t co = 0; co < s.Cout; ++co) {
      const float* dyr = dy + (n * s.Cout + co) * lout;  // dyr: (Lout)
      for (int64_t j = 0; j < s.k; ++j) {
        const float wv = w[(co * s.Cin + ci) * s.k + j];
        const int64_t shift = j * s.dilation - s.padding;
        for (int64_t l = 0; l < lout; ++l) {
          const int64_t pos = l * s.stride + shift;
          if (pos >= 0 && pos < s.L) dxr[pos] += wv * dyr[l];
        }
      }
    }
  }
}

}  // namespace stacom
