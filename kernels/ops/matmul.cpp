// kernels/ops/matmul.cpp — batched matmul as a loop of gemm_f32 calls (see matmul.h). Each GEMM is
// thread-count independent, and batches run in ascending order, so the whole op is too.
#include "kernels/ops/matmul.h"

namespace stacom {

namespace {
inline int64_t lda_of(const BmmShape& s) { return s.ta == Trans::No ? s.K : s.M; }  // A: (M,K) or (K,M)
inline int64_t ldb_of(const BmmShape& s) { return s.tb == Trans::No ? s.N : s.K; }  // B: (K,N) or (N,K)
}  // namespace

void bmm_forward_f32(const BmmShape& s, const float* A, const float* B, float* C) {
  for (int64_t i = 0; i < s.batch; ++i)
    gemm_f32(s.ta, s.tb, s.M, s.N, s.K, 1.f, A + i * s.stride_a, lda_of(s), B + i * s.stride_b, ldb_of(s), 0.f,
             C + i * s.M * s.N, s.N);
}

void bmm_backward_f32(const BmmShape& s, const float* A, const float* B, const float* dC, float* dA, float* dB) {
  const int64_t lda = lda_of(s), ldb = ldb_of(s);
  for (int64_t i = 0; i < s.batch; ++i) {
    const float* a = A + i * s.stride_a;   // a: (M, K) or (K, M)
    const float* b = B + i * s.stride_b;   // b: (K, N) or (N, K)
    const float* dc = dC + i * s.M * s.N;  // dc: (M, N)
    if (dA) {
      float* da = dA + i * s.stride_a;
      if (s.ta == Trans::No)  // da (M, K) += dc (M, N) · op(B)ᵀ (N, K)
        gemm_f32(Trans::No, s.tb == Trans::No ? Trans::Yes : Trans::No, s.M, s.K, s.N, 1.f, dc, s.N, b, ldb, 1.f, da,
                 lda);
      else  // A stored (K, M): da (K, M) += op(B) (K, N) · dcᵀ (N, M)
        gemm_f32(s.tb, Trans::Yes, s.K, s.M, s.N, 1.f, b, ldb, dc, s.N, 1.f, da, lda);
    }
    if (dB) {
      float* db = dB + i * s.stride_b;
      if (s.tb == Trans::No)  // db (K, N) += op(A)ᵀ (K, M) · dc (M, N)
        gemm_f32(s.ta == Trans::No ? Trans::Yes : Trans::No, Trans::No, s.K, s.N, s.M, 1.f, a, lda, dc, s.N, 1.f, db,
                 ldb);
      else  // B stored (N, K): db (N, K) += dcᵀ (N, M) · op(A) (M, K)
        gemm_f32(Trans::Yes, s.ta, s.N, s.K, s.M, 1.f, dc, s.N, a, lda, 1.f, db, ldb);
    }
  }
}

}  // namespace stacom
