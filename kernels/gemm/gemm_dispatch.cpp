// kernels/gemm/gemm_dispatch.cpp — chooses the GEMM kernel for this CPU.
// For now every call runs the reference loop; the packed micro-kernels replace it.
#include "kernels/gemm.h"

namespace stacom {

void gemm_f32(Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
              const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
  gemm_ref<float>(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
}

}  // namespace stacom
