// kernels/gemm.h — single-precision matrix multiplication, the engine's hot loop.
//
//   C[M,N] = alpha · op(A)[M,K] · op(B)[K,N] + beta · C        (row-major, leading dimensions in elements)
//
// op(X) is X or Xᵀ. A linear layer y = x·Wᵀ + b (W stored (out, in) as PyTorch does) is
// gemm_f32(NoTrans, Trans, rows, out, in, 1, x, in, W, in, 0, y, out) followed by the bias.
// gemm_f32 dispatches at run time to the fastest kernel the CPU supports (kernels/cpu.h); every
// variant sums over k in the same blocked order whatever the thread count, so results are
// bitwise independent of OpenMP's thread count. gemm_ref is the naive triple loop kept as the
// reference (templated so gradient checks can run it in double).
#pragma once

#include <cstdint>

#include "kernels/cpu.h"

namespace stacom {

enum class Trans : uint8_t { No, Yes };

// Bad arguments (negative sizes, a leading dimension smaller than the stored rows, null pointers
// for a non-empty product) throw std::invalid_argument naming the argument. C is not read when
// beta == 0 (it may hold NaN). Tiny problems take an unpacked single-threaded path.
void gemm_f32(Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
              const float* B, int64_t ldb, float beta, float* C, int64_t ldc);

// The same with the instruction set forced (tests, benchmarks); throws std::invalid_argument when
// the CPU lacks it.
void gemm_f32_isa(Isa isa, Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A,
                  int64_t lda, const float* B, int64_t ldb, float beta, float* C, int64_t ldc);

// The packed micro-kernel gemm_f32 uses (e.g. "gemm_f32_avx512_8x48"), or the one of isa.
const char* gemm_f32_kernel_name();
const char* gemm_f32_kernel_name(Isa isa);

// Naive reference: C = alpha·op(A)·op(B) + beta·C, accumulating in T, k ascending.
template <class T>
void gemm_ref(Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
              int64_t ldb, T beta, T* C, int64_t ldc) {
  for (int64_t i = 0; i < M; ++i)
    for (int64_t j = 0; j < N; ++j) {
      T acc = 0;
      for (int64_t k = 0; k < K; ++k) {
        const T a = ta == Trans::No ? A[i * lda + k] : A[k * lda + i];
        const T b = tb == Trans::No ? B[k * ldb + j] : B[j * ldb + k];
        acc += a * b;
      }
      C[i * ldc + j] = alpha * acc + (beta == T(0) ? T(0) : beta * C[i * ldc + j]);
    }
}

}  // namespace stacom
