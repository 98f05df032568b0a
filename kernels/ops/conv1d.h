// kernels/ops/conv1d.h — 1-D convolution with torch F.conv1d semantics (groups = 1, zero padding),
// forward and input-gradient backward side by side (float32; naive templates in reference/conv1d_ref.h).
//   x: (N, Cin, L), weight: (Cout, Cin, k), bias: (Cout) or nullptr → y: (N, Cout, Lout),
//   Lout = ⌊(L + 2·padding − dilation·(k − 1) − 1) / stride⌋ + 1,
//   y[n, co, l] = b[co] + Σ_ci Σ_j w[co, ci, j] · x[n, ci, l·stride − padding + j·dilation].
// Kernel size 1 with stride 1 and no padding (a per-position linear layer, e.g. the discriminator's
// 1×1 convolutions) is one GEMM per batch item; the general case is a direct loop, each output row
// owned by one thread.
#pragma once

#include <cstdint>

namespace stacom {

struct Conv1dShape {
  int64_t N = 1, Cin = 0, L = 0, Cout = 0, k = 1;
  int64_t stride = 1, padding = 0, dilation = 1;
  // Lout, or ≤ 0 when the kernel does not fit.
  int64_t out_len() const { return (L + 2 * padding - dilation * (k - 1) - 1) / stride + 1; }
  bool is_pointwise() const { return k == 1 && stride == 1 && padding == 0; }
};

void conv1d_forward_f32(const Conv1dShape& s, const float* x, const float* weight, const float* bias, float* y);
// Inverts it for x: dx[n, ci, l·stride − padding + j·dilation] += Σ_co w[co, ci, j] · dy[n, co, l].
void conv1d_backward_input_f32(const Conv1dShape& s, const float* dy, const float* weight, float* dx);

}  // namespace stacom
