// kernels/gemm/gemm_pack_avx.h — the transposing pack with 8×8 register transposes (AVX), shared by
// gemm_avx2.cpp and gemm_avx512.cpp. Include only from files compiled with -mavx2. Internal linkage
// for the same reason as gemm_pack.h: each ISA file keeps its own copy.
#pragma once

#include <immintrin.h>

#include <cstdint>

namespace stacom::gemm_detail {
namespace {

// Transposes the 8×8 block in r[0..7] (r[i] = row i) in place: afterwards r[i] = column i.
// The classic unpack → shuffle → 128-bit-lane permute sequence (Intel optimisation manual, §"matrix transposition").
inline void transpose8x8(__m256 r[8]) {
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
  const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
  const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
  const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
  r[0] = _mm256_permute2f128_ps(u0, u4, 0x20);
  r[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
  r[2] = _mm256_permute2f128_ps(u2, u6, 0x20);
  r[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
  r[4] = _mm256_permute2f128_ps(u0, u4, 0x31);
  r[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
  r[6] = _mm256_permute2f128_ps(u2, u6, 0x31);
  r[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}

// Same contract as panel_from_rows_scalar<P> (gemm_pack.h): dst[k·P + r] = src[r·ld + k], zero
// rows beyond `rows`. Whole groups of 8 rows × 8 k go through transpose8x8; the rest is scalar.
// src: (rows, ld); dst: (kc, P)
template <int P>
inline void panel_from_rows_avx(const float* src, int64_t ld, int rows, int64_t kc, float* dst) {
  static_assert(P % 8 == 0, "8-row groups must tile the panel");
  int r0 = 0;
  for (; r0 + 8 <= rows; r0 += 8) {
    const float* s = src + r0 * ld;
    int64_t k = 0;
    for (; k + 8 <= kc; k += 8) {
      __m256 r[8];  // r: (8 rows, 8 k) → (8 k, 8 rows)
      for (int i = 0; i < 8; ++i) r[i] = _mm256_loadu_ps(s + i * ld + k);
      transpose8x8(r);
      for (int i = 0; i < 8; ++i) _mm256_storeu_ps(dst + (k + i) * P + r0, r[i]);
    }
    for (; k < kc; ++k)
      for (int i = 0; i < 8; ++i) dst[k * P + r0 + i] = s[i * ld + k];
  }
  if (r0 == P) return;
  for (int64_t k = 0; k < kc; ++k) {
    float* d = dst + k * P;
    for (int r = r0; r < rows; ++r) d[r] = src[r * ld + k];
    for (int r = rows; r < P; ++r) d[r] = 0.f;
  }
}

}  // namespace
}  // namespace stacom::gemm_detail
