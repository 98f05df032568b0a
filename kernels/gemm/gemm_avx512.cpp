// kernels/gemm/gemm_avx512.cpp — AVX-512 micro-kernels (MR rows × 16·NV columns of C in zmm
// registers) and their packing routines; compiled with -mavx512f/bw/dq/vl (kernels/CMakeLists.txt).
//
// The register tile: MR·NV accumulators + NV B vectors + one broadcast A value must fit the 32 zmm
// registers. Per k step the kernel loads NV vectors of B and MR scalars of A (broadcast) for MR·NV
// FMAs, so a tall-and-wide tile keeps the two FMA pipes busier than the load ports.
#include <immintrin.h>

#include <iterator>

#include "kernels/gemm/gemm_internal.h"
#include "kernels/gemm/gemm_pack.h"
#include "kernels/gemm/gemm_pack_avx.h"

namespace stacom::gemm_detail {

namespace {

// Lanes of column vector v (columns 16v .. 16v+15) that lie within n columns.
inline __mmask16 column_mask(int n, int v) {
  const int valid = n - 16 * v;
  if (valid >= 16) return __mmask16(0xFFFF);
  if (valid <= 0) return __mmask16(0);
  return __mmask16((1u << valid) - 1u);
}

// ap: (kc, MR), bp: (kc, 16·NV) 64-byte aligned; C: (m, n) with row stride ldc.
template <int MR, int NV>
void micro_kernel_avx512(int64_t kc, const float* ap, const float* bp, float* C, int64_t ldc, int m, int n,
                         float alpha, float beta) {
  constexpr int NR = 16 * NV;
  static_assert(MR * NV + NV + 1 <= 32, "the tile must fit the 32 zmm registers");
  __m512 acc[MR][NV];  // acc: (MR, NV·16), the C tile before alpha/beta
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i)
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[i][v] = _mm512_setzero_ps();

  for (int64_t k = 0; k < kc; ++k) {
    __m512 b[NV];  // b: (NV·16,), row k of the B panel
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) b[v] = _mm512_load_ps(bp + k * NR + 16 * v);
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      const __m512 a = _mm512_set1_ps(ap[k * MR + i]);
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) acc[i][v] = _mm512_fmadd_ps(a, b[v], acc[i][v]);
    }
  }

  // C = alpha·acc + beta·C (as a product and a sum, like the portable kernel), masked to m × n.
  const __m512 alpha_v = _mm512_set1_ps(alpha), beta_v = _mm512_set1_ps(beta);
  __mmask16 mask[NV];
#pragma GCC unroll 4
  for (int v = 0; v < NV; ++v) mask[v] = column_mask(n, v);
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i) {
    if (i >= m) break;
    float* c = C + i * ldc;
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) {
      __m512 r = _mm512_mul_ps(alpha_v, acc[i][v]);
      if (beta != 0.f) r = _mm512_add_ps(r, _mm512_mul_ps(beta_v, _mm512_maskz_loadu_ps(mask[v], c + 16 * v)));
      _mm512_mask_storeu_ps(c + 16 * v, mask[v], r);
    }
  }
}

template <int MR, int NV>
constexpr GemmKernel make_avx512_kernel(const char* name, int kc, int mc) {
  constexpr int NR = 16 * NV;
  GemmKernel k{};
  k.name = name;
  k.isa = Isa::Avx512;
  k.mr = MR;
  k.nr = NR;
  k.kc = kc;
  k.mc = mc;
  if constexpr (MR % 8 == 0)
    k.pack_a = pack_a_panels<MR, panel_from_rows_avx<MR>>;
  else
    k.pack_a = pack_a_panels<MR, panel_from_rows_scalar<MR>>;
  k.pack_b = pack_b_panels<NR, panel_from_rows_avx<NR>>;
  k.micro = micro_kernel_avx512<MR, NV>;
  k.small = gemm_small<16>;
  return k;
}

// Tile shapes measured on the development machine (benchmarks: `stacom-bench --case gemm`);
// the first is the default. Every entry is tested (tests/kernels/test_gemm.cpp).
constexpr GemmKernel kAvx512Kernels[] = {
    make_avx512_kernel<8, 3>("gemm_f32_avx512_8x48", 256, 256),
    make_avx512_kernel<8, 2>("gemm_f32_avx512_8x32", 256, 256),
    make_avx512_kernel<14, 2>("gemm_f32_avx512_14x32", 256, 252),
    make_avx512_kernel<6, 4>("gemm_f32_avx512_6x64", 256, 252),
};

}  // namespace

const GemmKernel& gemm_kernel_avx512() { return kAvx512Kernels[0]; }

std::span<const GemmKernel> gemm_kernel_variants_avx512() { return {std::begin(kAvx512Kernels), std::end(kAvx512Kernels)}; }

}  // namespace stacom::gemm_detail
