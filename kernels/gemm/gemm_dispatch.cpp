// kernels/gemm/gemm_dispatch.cpp — the public GEMM entry points: argument checks, the choice of
// ISA (kernels/cpu.h) and of the path (unpacked for tiny problems, packed and blocked otherwise).
#include <stdexcept>
#include <string>

#include "kernels/cpu.h"
#include "kernels/gemm.h"
#include "kernels/gemm/gemm_internal.h"

namespace stacom {

namespace gemm_detail {

const GemmKernel& gemm_kernel_for(Isa isa) {
  if (!isa_supported(isa))
    throw std::invalid_argument(std::string("gemm: instruction set ") + isa_name(isa) +
                                " is not supported by this CPU");
  switch (isa) {
    case Isa::Avx512:
      return gemm_kernel_avx512();
    case Isa::Avx2:
      return gemm_kernel_avx2();
    case Isa::Generic:
      break;
  }
  return gemm_kernel_generic();
}

std::span<const GemmKernel> gemm_kernel_variants_for(Isa isa) {
  (void)gemm_kernel_for(isa);  // the same error when the CPU lacks isa
  return isa == Isa::Avx512 ? gemm_kernel_variants_avx512()
         : isa == Isa::Avx2 ? gemm_kernel_variants_avx2()
                            : gemm_kernel_variants_generic();
}

}  // namespace gemm_detail

namespace {

void check_arguments(Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, const float* A, int64_t lda, const float* B,
                     int64_t ldb, const float* C, int64_t ldc) {
  const auto fail = [](const std::string& what) { throw std::invalid_argument("gemm_f32: " + what); };
  if (M < 0 || N < 0 || K < 0)
    fail("negative size M=" + std::to_string(M) + " N=" + std::to_string(N) + " K=" + std::to_string(K));
  // Stored shapes: A is (M, K) or, transposed, (K, M); B is (K, N) or (N, K); C is (M, N).
  const int64_t a_cols = ta == Trans::No ? K : M, b_cols = tb == Trans::No ? N : K;
  if (lda < std::max<int64_t>(1, a_cols))
    fail("lda=" + std::to_string(lda) + " is less than the " + std::to_string(a_cols) + " columns of the stored A");
  if (ldb < std::max<int64_t>(1, b_cols))
    fail("ldb=" + std::to_string(ldb) + " is less than the " + std::to_string(b_cols) + " columns of the stored B");
  if (ldc < std::max<int64_t>(1, N))
    fail("ldc=" + std::to_string(ldc) + " is less than the " + std::to_string(N) + " columns of C");
  if (M > 0 && N > 0 && C == nullptr) fail("C is null");
  if (M > 0 && N > 0 && K > 0 && (A == nullptr || B == nullptr)) fail("A or B is null");
}

// Tiny problems skip packing and threads: a row or column of outputs, or too little work to
// amortise packing panels. A function of the shape alone (determinism).
bool use_small_path(int64_t M, int64_t N, int64_t K) { return M <= 2 || N <= 2 || M * N * K <= 32 * 32 * 32; }

}  // namespace

void gemm_f32_isa(Isa isa, Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A,
                  int64_t lda, const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
  check_arguments(ta, tb, M, N, K, A, lda, B, ldb, C, ldc);
  const gemm_detail::GemmKernel& kernel = gemm_detail::gemm_kernel_for(isa);
  if (M == 0 || N == 0) return;
  if (K == 0) {  // C = alpha·0 + beta·C, C not read when beta == 0 (as gemm_ref)
    for (int64_t i = 0; i < M; ++i)
      for (int64_t j = 0; j < N; ++j) C[i * ldc + j] = beta == 0.f ? 0.f : beta * C[i * ldc + j];
    return;
  }
  if (use_small_path(M, N, K))
    kernel.small(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
  else
    gemm_detail::gemm_packed(kernel, ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
}

void gemm_f32(Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
              const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
  gemm_f32_isa(active_isa(), ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
}

const char* gemm_f32_kernel_name(Isa isa) { return gemm_detail::gemm_kernel_for(isa).name; }
const char* gemm_f32_kernel_name() { return gemm_f32_kernel_name(active_isa()); }

}  // namespace stacom
