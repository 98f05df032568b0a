// kernels/gemm/gemm_avx512.cpp — AVX-512 micro-kernels (MR rows × 16·NV columns of C in zmm
// registers) and their packing routines; compiled with -mavx512f/bw/dq/vl (kernels/CMakeLists.txt).
//
// The register tile: MR·NV accumulators + NV B vectors + one broadcast A value must fit the 32 zmm
// registers. Per k step the kernel loads NV vectors of B and MR scalars of A (broadcast) for MR·NV
// FMAs, so a tall-and-wide tile keeps the two FMA pipes busier than the load ports.
// GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsics (their _mm512_undefined_ps
// placeholder operand, GCC bug 105593) wherever they are inlined; the warning is about the header's
// code, so it is silenced for the header only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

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

// The value v, opaque to the optimiser: GCC contracts a vector product and a later sum into one FMA
// where it sees fit (-ffp-contract=fast is its default), and may do so in one instantiation of a
// micro-kernel and not in another. Around the epilogue's products this keeps them a product and a sum
// everywhere, so every tile shape (and the strided-A form) gives the same bits.
inline __m512 opaque(__m512 v) {
  asm("" : "+v"(v));
  return v;
}

// ap: (kc, MR) with k steps a_step floats apart (MR, a compile-time constant, unless kStridedA),
// bp: (kc, 16·NV) 64-byte aligned; C: (m, n) with row stride ldc.
// C2 (null, or a second destination: micro_dual) receives alpha2·P + beta2·C2 + bias2 likewise.
template <int MR, int NV, bool kStridedA>
[[gnu::always_inline]] inline void micro_tile_avx512(int64_t kc, const float* ap, int64_t a_step, const float* bp,
                                                     float* C, int64_t ldc, int m, int n, float alpha, float beta,
                                                     const float* bias, const float* prefetch, float* C2 = nullptr,
                                                     float alpha2 = 0.f, float beta2 = 0.f,
                                                     const float* bias2 = nullptr) {
  constexpr int NR = 16 * NV;
  const int64_t as = kStridedA ? a_step : MR;
  static_assert(MR * NV + NV + 1 <= 32, "the tile must fit the 32 zmm registers");
  __m512 acc[MR][NV];  // acc: (MR, NV·16), the C tile before alpha/beta
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i)
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[i][v] = _mm512_setzero_ps();

  // Bring the C tile toward L1 while the k loop runs (it is read for beta ≠ 0 and written at the end),
  // with write intent (PREFETCHW, -mprfchw; every AVX-512 CPU has it): a plain T0 prefetch left products
  // into a C that is not in cache clearly slower (benchmarks/README.md). The AVX2 kernels showed no
  // difference and have no C prefetch.
  const auto prefetch_tile = [&](const float* Cd) {
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      if (i >= m) break;
        // Every line the row's NR floats touch (NR/16 + 1 when the row does not start on a line).
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) __builtin_prefetch(Cd + i * ldc + 16 * v, 1, 3);
      __builtin_prefetch(Cd + i * ldc + NR - 1, 1, 3);
    }
  };
  prefetch_tile(C);
  if (C2) prefetch_tile(C2);

  const auto k_step = [&](int64_t k) {
    __m512 b[NV];  // b: (NV·16,), row k of the B panel
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) b[v] = _mm512_load_ps(bp + k * NR + 16 * v);
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      const __m512 a = _mm512_set1_ps(ap[k * as + i]);
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) acc[i][v] = _mm512_fmadd_ps(a, b[v], acc[i][v]);
    }
  };
  // Groups of 4 k steps with one prefetched line each (gemm_internal.h); without a prefetch target the
  // line is the current B row (already on its way: a no-op, cheaper than a branch in the loop).
  // The non-temporal hint: the cold-weight 128-row products ran a little faster with it than with T1 on
  // the development machine (benchmarks/README.md); not measured on other AVX-512 CPUs, so the AVX2
  // kernels keep T1.
  static_assert(kPrefetchFloatsPerK * 4 == 16, "one 64-byte line per 4 k steps");
  const char* pf = reinterpret_cast<const char*>(prefetch ? prefetch : bp);
  const int64_t pf_step = prefetch ? 64 : 0;
  int64_t k = 0;
  for (; k + 4 <= kc; k += 4) {
    _mm_prefetch(pf, _MM_HINT_NTA);
    pf += pf_step;
#pragma GCC unroll 4
    for (int u = 0; u < 4; ++u) k_step(k + u);
  }
  for (; k < kc; ++k) k_step(k);

  // C = alpha·acc + beta·C (as a product and a sum, like the portable kernel) + bias, masked to m × n.
  __mmask16 mask[NV];
#pragma GCC unroll 4
  for (int v = 0; v < NV; ++v) mask[v] = column_mask(n, v);
  const auto write = [&](float* Cd, float al, float be, const float* bi) {
    const __m512 alpha_v = _mm512_set1_ps(al), beta_v = _mm512_set1_ps(be);
    __m512 bias_v[NV];
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) bias_v[v] = bi ? _mm512_maskz_loadu_ps(mask[v], bi + 16 * v) : _mm512_setzero_ps();
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      if (i >= m) break;
      float* c = Cd + i * ldc;
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) {
        __m512 r = opaque(_mm512_mul_ps(alpha_v, acc[i][v]));
        if (be != 0.f) r = _mm512_add_ps(r, opaque(_mm512_mul_ps(beta_v, _mm512_maskz_loadu_ps(mask[v], c + 16 * v))));
        if (bi) r = _mm512_add_ps(r, bias_v[v]);
        _mm512_mask_storeu_ps(c + 16 * v, mask[v], r);
      }
    }
  };
  write(C, alpha, beta, bias);
  if (C2) write(C2, alpha2, beta2, bias2);
}

template <int MR, int NV>
void micro_kernel_avx512(int64_t kc, const float* ap, const float* bp, float* C, int64_t ldc, int m, int n, float alpha,
                         float beta, const float* bias, const float* prefetch) {
  micro_tile_avx512<MR, NV, false>(kc, ap, MR, bp, C, ldc, m, n, alpha, beta, bias, prefetch);
}

template <int MR, int NV>
void micro_kernel_avx512_dual(int64_t kc, const float* ap, const float* bp, const float* prefetch, int m, int n,
                              int64_t ldc, float* C, float alpha, float beta, const float* bias, float* C2,
                              float alpha2, float beta2, const float* bias2) {
  micro_tile_avx512<MR, NV, false>(kc, ap, MR, bp, C, ldc, m, n, alpha, beta, bias, prefetch, C2, alpha2, beta2, bias2);
}

template <int MR, int NV>
void micro_kernel_avx512_strided_a(int64_t kc, const float* ap, int64_t a_step, const float* bp, float* C, int64_t ldc,
                                   int m, int n, float alpha, float beta) {
  micro_tile_avx512<MR, NV, true>(kc, ap, a_step, bp, C, ldc, m, n, alpha, beta, nullptr, nullptr);
}

// Transposes the 16×16 block in r[0..15] (r[i] = row i) in place: afterwards r[j] = column j.
// Unpack and shuffle as in transpose8x8 (gemm_pack_avx.h) leave, in 128-bit lane L of u[4g + c],
// rows 4g..4g+3 at column 4L + c; two rounds of 128-bit-lane shuffles then gather lane L of
// u[c], u[4+c], u[8+c], u[12+c] into column 4L + c.
inline void transpose16x16(__m512 r[16]) {
  __m512 t[16], u[16];
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  for (int g = 0; g < 4; ++g) {
    u[4 * g + 0] = _mm512_shuffle_ps(t[4 * g], t[4 * g + 2], 0x44);
    u[4 * g + 1] = _mm512_shuffle_ps(t[4 * g], t[4 * g + 2], 0xEE);
    u[4 * g + 2] = _mm512_shuffle_ps(t[4 * g + 1], t[4 * g + 3], 0x44);
    u[4 * g + 3] = _mm512_shuffle_ps(t[4 * g + 1], t[4 * g + 3], 0xEE);
  }
  for (int c = 0; c < 4; ++c) {
    const __m512 v0 = _mm512_shuffle_f32x4(u[c], u[4 + c], 0x44);       // lanes a0 a1 b0 b1
    const __m512 v1 = _mm512_shuffle_f32x4(u[c], u[4 + c], 0xEE);       // lanes a2 a3 b2 b3
    const __m512 w0 = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0x44);  // lanes c0 c1 d0 d1
    const __m512 w1 = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0xEE);  // lanes c2 c3 d2 d3
    r[0 + c] = _mm512_shuffle_f32x4(v0, w0, 0x88);                      // lane 0 of a, b, c, d
    r[4 + c] = _mm512_shuffle_f32x4(v0, w0, 0xDD);                      // lane 1
    r[8 + c] = _mm512_shuffle_f32x4(v1, w1, 0x88);                      // lane 2
    r[12 + c] = _mm512_shuffle_f32x4(v1, w1, 0xDD);                     // lane 3
  }
}

// Same contract as panel_from_rows_scalar<P> (gemm_pack.h); groups of 16 rows × 16 k go through
// transpose16x16, the remaining rows through the 8×8 AVX version.
// src: (rows, ld); dst: (kc, P)
template <int P>
void panel_from_rows_avx512(const float* src, int64_t ld, int rows, int64_t kc, float* dst) {
  static_assert(P % 16 == 0, "16-row groups must tile the panel");
  int r0 = 0;
  for (; r0 + 16 <= rows; r0 += 16) {
    const float* s = src + r0 * ld;
    int64_t k = 0;
    for (; k + 16 <= kc; k += 16) {
      __m512 r[16];  // r: (16 rows, 16 k) → (16 k, 16 rows)
      for (int i = 0; i < 16; ++i) r[i] = _mm512_loadu_ps(s + i * ld + k);
      transpose16x16(r);
      for (int i = 0; i < 16; ++i) _mm512_storeu_ps(dst + (k + i) * P + r0, r[i]);
    }
    for (; k < kc; ++k)
      for (int i = 0; i < 16; ++i) dst[k * P + r0 + i] = s[i * ld + k];
  }
  if (r0 == P) return;
  // The last rows < 16: as a narrower panel of the 8×8 routine, written at column offset r0.
  // (panel_from_rows_avx zero-fills columns rows..P-1 of the sub-panel, which are ours to fill.)
  const int rest = rows - r0;
  if (rest >= 8) {
    const float* s = src + r0 * ld;
    int64_t k = 0;
    for (; k + 8 <= kc; k += 8) {
      __m256 r[8];
      for (int i = 0; i < 8; ++i) r[i] = _mm256_loadu_ps(s + i * ld + k);
      transpose8x8(r);
      for (int i = 0; i < 8; ++i) _mm256_storeu_ps(dst + (k + i) * P + r0, r[i]);
    }
    for (; k < kc; ++k)
      for (int i = 0; i < 8; ++i) dst[k * P + r0 + i] = s[i * ld + k];
    r0 += 8;
  }
  for (int64_t k = 0; k < kc; ++k) {
    float* d = dst + k * P;
    for (int r = r0; r < rows; ++r) d[r] = src[r * ld + k];
    for (int r = rows; r < P; ++r) d[r] = 0.f;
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
  k.pack_b = pack_b_panels<NR, panel_from_rows_avx512<NR>>;
  k.micro = micro_kernel_avx512<MR, NV>;
  k.micro_strided_a = micro_kernel_avx512_strided_a<MR, NV>;
  k.micro_dual = micro_kernel_avx512_dual<MR, NV>;
  if constexpr (MR % 8 == 0)
    k.pack_a_sum = pack_a_sum_panels<MR, panel_from_rows_avx<MR>>;
  else
    k.pack_a_sum = pack_a_sum_panels<MR, panel_from_rows_scalar<MR>>;
  k.small = gemm_small<16>;
  return k;
}

// Tile shapes measured on the development machine (benchmarks: `stacom-bench --case gemm`);
// the first is the default. Every entry is tested (tests/kernels/test_gemm.cpp).
constexpr GemmKernel kAvx512Kernels[] = {
    make_avx512_kernel<8, 3>("gemm_f32_avx512_8x48", 512, 256),
    make_avx512_kernel<8, 2>("gemm_f32_avx512_8x32", 512, 256),
    make_avx512_kernel<14, 2>("gemm_f32_avx512_14x32", 256, 252),
    make_avx512_kernel<6, 4>("gemm_f32_avx512_6x64", 256, 252),
};

}  // namespace

const GemmKernel& gemm_kernel_avx512() { return kAvx512Kernels[0]; }

std::span<const GemmKernel> gemm_kernel_variants_avx512() {
  return {std::begin(kAvx512Kernels), std::end(kAvx512Kernels)};
}

}  // namespace stacom::gemm_detail
