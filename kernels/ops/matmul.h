// kernels/ops/matmul.h — batched matrix multiplication C[i] = op(A[i]) · op(B[i]), forward and
// input-gradient backward side by side (float32 on gemm_f32; naive templates in
// reference/matmul_ref.h). op(X) is X or Xᵀ (Trans), matrices row-major and contiguous per batch.
// A batch stride of 0 shares one matrix across the batch (e.g. (B, M, K) · (K, N)); its gradient
// then sums over the batch, batch index ascending.
#pragma once

#include <cstdint>

#include "kernels/gemm.h"

namespace stacom {

struct BmmShape {
  int64_t batch = 1, M = 0, N = 0, K = 0;
  Trans ta = Trans::No, tb = Trans::No;  // A stored (M, K) or (K, M); B stored (K, N) or (N, K)
  int64_t stride_a = 0, stride_b = 0;    // elements between batch items (0: shared)
};

// C: (batch, M, N) = op(A) · op(B)
void bmm_forward_f32(const BmmShape& s, const float* A, const float* B, float* C);

// Inverts C = op(A)·op(B):  dA += dC·op(B)ᵀ (stored as A is),  dB += op(A)ᵀ·dC (stored as B is).
// dA / dB nullptr skip that input; shared (stride 0) inputs accumulate over the batch.
void bmm_backward_f32(const BmmShape& s, const float* A, const float* B, const float* dC, float* dA, float* dB);

}  // namespace stacom
