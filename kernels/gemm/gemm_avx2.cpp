// kernels/gemm/gemm_avx2.cpp — AVX2 + FMA micro-kernels (MR rows × 8·NV columns of C in ymm
// registers) and their packing routines; compiled with -mavx2 -mfma (kernels/CMakeLists.txt).
// 16 ymm registers: MR·NV accumulators + NV B vectors + one broadcast, e.g. 6×16 = 12 + 2 + 1.
#include <immintrin.h>

#include <iterator>

#include "kernels/gemm/gemm_internal.h"
#include "kernels/gemm/gemm_pack.h"
#include "kernels/gemm/gemm_pack_avx.h"

namespace stacom::gemm_detail {

namespace {

// All-ones lanes for the columns of vector v (8v .. 8v+7) that lie within n columns.
inline __m256i column_mask(int n, int v) {
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(n - 8 * v), lane);
}

// The value v, opaque to the optimiser, so that the epilogue's products are never contracted into an
// FMA with the sums that follow (see the AVX-512 file).
inline __m256 opaque(__m256 v) {
  asm("" : "+x"(v));
  return v;
}

// ap: (kc, MR) with k steps a_step floats apart (MR, a compile-time constant, unless kStridedA),
// bp: (kc, 8·NV) 32-byte aligned; C: (m, n) with row stride ldc.
// C2 (null, or a second destination: micro_dual) receives alpha2·P + beta2·C2 + bias2 likewise.
template <int MR, int NV, bool kStridedA>
[[gnu::always_inline]] inline void micro_tile_avx2(int64_t kc, const float* ap, int64_t a_step, const float* bp,
                                                   float* C, int64_t ldc, int m, int n, float alpha, float beta,
                                                   const float* bias, const float* prefetch, float* C2 = nullptr,
                                                   float alpha2 = 0.f, float beta2 = 0.f,
                                                   const float* bias2 = nullptr) {
  constexpr int NR = 8 * NV;
  const int64_t as = kStridedA ? a_step : MR;
  static_assert(MR * NV + NV + 1 <= 16, "the tile must fit the 16 ymm registers");
  __m256 acc[MR][NV];  // acc: (MR, NV·8), the C tile before alpha/beta
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i)
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[i][v] = _mm256_setzero_ps();

  const auto k_step = [&](int64_t k) {
    __m256 b[NV];  // b: (NV·8,), row k of the B panel
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) b[v] = _mm256_load_ps(bp + k * NR + 8 * v);
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      const __m256 a = _mm256_broadcast_ss(ap + k * as + i);
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) acc[i][v] = _mm256_fmadd_ps(a, b[v], acc[i][v]);
    }
  };
  // One prefetched line per 4 k steps, as in the AVX-512 kernel (gemm_internal.h).
  const char* pf = reinterpret_cast<const char*>(prefetch ? prefetch : bp);
  const int64_t pf_step = prefetch ? 64 : 0;
  int64_t k = 0;
  for (; k + 4 <= kc; k += 4) {
    _mm_prefetch(pf, _MM_HINT_T1);
    pf += pf_step;
    for (int u = 0; u < 4; ++u) k_step(k + u);
  }
  for (; k < kc; ++k) k_step(k);

  const bool full = n == NR;
  const auto write = [&](float* Cd, float al, float be, const float* bi) {
    const __m256 alpha_v = _mm256_set1_ps(al), beta_v = _mm256_set1_ps(be);
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      if (i >= m) break;
      float* c = Cd + i * ldc;
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) {
        __m256 r = opaque(_mm256_mul_ps(alpha_v, acc[i][v]));
        if (full) {
          if (be != 0.f) r = _mm256_add_ps(r, opaque(_mm256_mul_ps(beta_v, _mm256_loadu_ps(c + 8 * v))));
          if (bi) r = _mm256_add_ps(r, _mm256_loadu_ps(bi + 8 * v));
          _mm256_storeu_ps(c + 8 * v, r);
        } else {
          const __m256i mask = column_mask(n, v);
          if (be != 0.f) r = _mm256_add_ps(r, opaque(_mm256_mul_ps(beta_v, _mm256_maskload_ps(c + 8 * v, mask))));
          if (bi) r = _mm256_add_ps(r, _mm256_maskload_ps(bi + 8 * v, mask));
          _mm256_maskstore_ps(c + 8 * v, mask, r);
        }
      }
    }
  };
  write(C, alpha, beta, bias);
  if (C2) write(C2, alpha2, beta2, bias2);
}

template <int MR, int NV>
void micro_kernel_avx2(int64_t kc, const float* ap, const float* bp, float* C, int64_t ldc, int m, int n, float alpha,
                       float beta, const float* bias, const float* prefetch) {
  micro_tile_avx2<MR, NV, false>(kc, ap, MR, bp, C, ldc, m, n, alpha, beta, bias, prefetch);
}

template <int MR, int NV>
void micro_kernel_avx2_dual(int64_t kc, const float* ap, const float* bp, const float* prefetch, int m, int n,
                            int64_t ldc, float* C, float alpha, float beta, const float* bias, float* C2, float alpha2,
                            float beta2, const float* bias2) {
  micro_tile_avx2<MR, NV, false>(kc, ap, MR, bp, C, ldc, m, n, alpha, beta, bias, prefetch, C2, alpha2, beta2, bias2);
}

template <int MR, int NV>
void micro_kernel_avx2_strided_a(int64_t kc, const float* ap, int64_t a_step, const float* bp, float* C, int64_t ldc,
                                 int m, int n, float alpha, float beta) {
  micro_tile_avx2<MR, NV, true>(kc, ap, a_step, bp, C, ldc, m, n, alpha, beta, nullptr, nullptr);
}

template <int MR, int NV>
constexpr GemmKernel make_avx2_kernel(const char* name, int kc, int mc) {
  constexpr int NR = 8 * NV;
  GemmKernel k{};
  k.name = name;
  k.isa = Isa::Avx2;
  k.mr = MR;
  k.nr = NR;
  k.kc = kc;
  k.mc = mc;
  if constexpr (MR % 8 == 0)
    k.pack_a = pack_a_panels<MR, panel_from_rows_avx<MR>>;
  else
    k.pack_a = pack_a_panels<MR, panel_from_rows_scalar<MR>>;
  k.pack_b = pack_b_panels<NR, panel_from_rows_avx<NR>>;
  k.micro = micro_kernel_avx2<MR, NV>;
  k.micro_strided_a = micro_kernel_avx2_strided_a<MR, NV>;
  k.micro_dual = micro_kernel_avx2_dual<MR, NV>;
  if constexpr (MR % 8 == 0)
    k.pack_a_sum = pack_a_sum_panels<MR, panel_from_rows_avx<MR>>;
  else
    k.pack_a_sum = pack_a_sum_panels<MR, panel_from_rows_scalar<MR>>;
  k.small = gemm_small<8>;
  return k;
}

// The first entry is the default; every entry is tested.
constexpr GemmKernel kAvx2Kernels[] = {
    make_avx2_kernel<6, 2>("gemm_f32_avx2_6x16", 256, 252),
    make_avx2_kernel<4, 3>("gemm_f32_avx2_4x24", 256, 256),
};

}  // namespace

const GemmKernel& gemm_kernel_avx2() { return kAvx2Kernels[0]; }

std::span<const GemmKernel> gemm_kernel_variants_avx2() { return {std::begin(kAvx2Kernels), std::end(kAvx2Kernels)}; }

}  // namespace stacom::gemm_detail
