// kernels/ops/linear.h — the linear layer y = x·Wᵀ + b with W stored (out, in) as PyTorch stores it,
// forward and input-gradient backward side by side (float32 on gemm_f32; naive templates in
// reference/linear_ref.h). No weight gradients: guidance differentiates with respect to inputs only.
#pragma once

#include <cstdint>

namespace stacom {

// x: (rows, in), weight: (out, in), bias: (out) or nullptr → y: (rows, out)
void linear_forward_f32(const float* x, const float* weight, const float* bias, int64_t rows, int64_t in, int64_t out,
                        float* y);

// Inverts y = x·Wᵀ + b for x:  dx (rows, in) += dy (rows, out) · W (out, in)
void linear_backward_input_f32(const float* dy, const float* weight, int64_t rows, int64_t in, int64_t out, float* dx);

}  // namespace stacom
