// kernels/ops/linear.cpp — linear layer on the engine's GEMM (see linear.h).
#include "kernels/ops/linear.h"

#include "kernels/gemm.h"

namespace stacom {

void linear_forward_f32(const float* x, const float* weight, const float* bias, int64_t rows, int64_t in, int64_t out,
                        float* y) {
  // y (rows, out) = x (rows, in) · Wᵀ (in, out)
  gemm_f32(Trans::No, Trans::Yes, rows, out, in, 1.f, x, in, weight, in, 0.f, y, out);
  if (!bias) return;
#pragma omp parallel for schedule(static) if (rows * out >= (1 << 15))
  for (int64_t r = 0; r < rows; ++r) {
    float* yr = y + r * out;  // yr: (out)
    for (int64_t o = 0; o < out; ++o) yr[o] += bias[o];
  }
}

void linear_backward_input_f32(const float* dy, const float* weight, int64_t rows, int64_t in, int64_t out, float* dx) {
  // dx (rows, in) += dy (rows, out) · W (out, in); beta = 1 accumulates into the tape's gradient.
  gemm_f32(Trans::No, Trans::No, rows, in, out, 1.f, dy, out, weight, in, 1.f, dx, in);
}

}  // namespace stacom
