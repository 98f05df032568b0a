// kernels/gemm/gemm_pack.h — portable packing routines, the portable micro-kernel and the small
// unpacked path, as templates each ISA file instantiates with its own compiler flags.
//
// Everything here has internal linkage (an unnamed namespace): the same template compiled in
// gemm_avx512.cpp with -mavx512f and in gemm_generic.cpp for baseline x86-64 must stay two
// separate functions. With external linkage the linker would keep one copy, possibly the AVX-512
// one, and the generic path would then crash on a CPU without AVX-512.
#pragma once

#include <algorithm>
#include <cstdint>

#include "kernels/gemm.h"

namespace stacom::gemm_detail {
namespace {

// dst[k·P + r] = src[r·ld + k] for r < rows, k < kc; zero for rows ≤ r < P.
// (rows of the source are contiguous in k: op(A) with A not transposed, op(B) with B transposed.)
// src: (rows, ld) with kc ≤ ld used; dst: (kc, P)
template <int P>
inline void panel_from_rows_scalar(const float* src, int64_t ld, int rows, int64_t kc, float* dst) {
  for (int64_t k = 0; k < kc; ++k) {
    float* d = dst + k * P;
    for (int r = 0; r < rows; ++r) d[r] = src[r * ld + k];
    for (int r = rows; r < P; ++r) d[r] = 0.f;
  }
}

// dst[k·P + c] = src[k·ld + c] for c < cols, k < kc; zero for cols ≤ c < P.
// (the source is contiguous along the panel: op(A) with A transposed, op(B) with B not transposed.)
// src: (kc, ld) with cols ≤ ld used; dst: (kc, P)
template <int P>
inline void panel_from_cols(const float* src, int64_t ld, int cols, int64_t kc, float* dst) {
  if (cols == P) {
    for (int64_t k = 0; k < kc; ++k) {
      const float* s = src + k * ld;
      float* d = dst + k * P;
      for (int c = 0; c < P; ++c) d[c] = s[c];  // fixed trip count: vectorised copy
    }
    return;
  }
  for (int64_t k = 0; k < kc; ++k) {
    const float* s = src + k * ld;
    float* d = dst + k * P;
    for (int c = 0; c < cols; ++c) d[c] = s[c];
    for (int c = cols; c < P; ++c) d[c] = 0.f;
  }
}

// Packs op(A)[i0 : i0+mc, k0 : k0+kc] into MR-row panels (gemm_internal.h). RowsToPanel is the
// transposing primitive (scalar here, 8×8 register transposes in the AVX files).
template <int MR, void (*RowsToPanel)(const float*, int64_t, int, int64_t, float*)>
void pack_a_panels(Trans ta, const float* A, int64_t lda, int64_t i0, int64_t k0, int64_t mc, int64_t kc, float* ap) {
  for (int64_t p = 0; p * MR < mc; ++p) {
    const int rows = int(std::min<int64_t>(MR, mc - p * MR));
    const int64_t i = i0 + p * MR;
    float* dst = ap + p * kc * MR;
    if (ta == Trans::No)
      RowsToPanel(A + i * lda + k0, lda, rows, kc, dst);  // op(A)[i][k] = A[i·lda + k]
    else
      panel_from_cols<MR>(A + k0 * lda + i, lda, rows, kc, dst);  // op(A)[i][k] = A[k·lda + i]
  }
}

// pack_a_sum (gemm_internal.h): (A1 + s2·A2)[0 : mc, 0 : kc] into MR-row panels. Each panel's rows are
// summed into a scratch block (L1-resident, kKBlock k steps at a time) and transposed from there by
// RowsToPanel; A2 null packs A1 as pack_a_panels does.
template <int MR, void (*RowsToPanel)(const float*, int64_t, int, int64_t, float*)>
void pack_a_sum_panels(const float* A1, const float* A2, float s2, int64_t lda, int64_t mc, int64_t kc, float* ap) {
  if (!A2) {
    pack_a_panels<MR, RowsToPanel>(Trans::No, A1, lda, 0, 0, mc, kc, ap);
    return;
  }
  constexpr int64_t kKBlock = 128;
  float sum[MR * kKBlock];  // sum: (rows, kb) with row stride kKBlock
  for (int64_t p = 0; p * MR < mc; ++p) {
    const int rows = int(std::min<int64_t>(MR, mc - p * MR));
    float* dst = ap + p * kc * MR;
    for (int64_t k0 = 0; k0 < kc; k0 += kKBlock) {
      const int64_t kb = std::min(kKBlock, kc - k0);
      for (int r = 0; r < rows; ++r) {
        const float* a1 = A1 + (p * MR + r) * lda + k0;
        const float* a2 = A2 + (p * MR + r) * lda + k0;
        float* s = sum + r * kKBlock;
        for (int64_t k = 0; k < kb; ++k) s[k] = a1[k] + s2 * a2[k];
      }
      // Panel rows k0 .. k0 + kb − 1 of this panel: dst + k0·MR, the same (kb, MR) layout.
      RowsToPanel(sum, kKBlock, rows, kb, dst + k0 * MR);
    }
  }
}

// Packs op(B)[k0 : k0+kc, j0 : j0+nc] into NR-column panels.
template <int NR, void (*RowsToPanel)(const float*, int64_t, int, int64_t, float*)>
void pack_b_panels(Trans tb, const float* B, int64_t ldb, int64_t k0, int64_t j0, int64_t kc, int64_t nc, float* bp) {
  for (int64_t q = 0; q * NR < nc; ++q) {
    const int cols = int(std::min<int64_t>(NR, nc - q * NR));
    const int64_t j = j0 + q * NR;
    float* dst = bp + q * kc * NR;
    if (tb == Trans::No)
      panel_from_cols<NR>(B + k0 * ldb + j, ldb, cols, kc, dst);  // op(B)[k][j] = B[k·ldb + j]
    else
      RowsToPanel(B + j * ldb + k0, ldb, cols, kc, dst);  // op(B)[k][j] = B[j·ldb + k]
  }
}

// Portable micro-kernel: plain loops over a register tile the compiler vectorises along NR.
// ap: (kc, MR) with k steps a_step floats apart (MR, a compile-time constant, unless kStridedA),
// bp: (kc, NR), C: (m, n) with row stride ldc.
// C2 (null, or a second destination: micro_dual) receives alpha2·P + beta2·C2 + bias2 likewise.
template <int MR, int NR, bool kStridedA>
inline void micro_tile_portable(int64_t kc, const float* ap, int64_t a_step, const float* bp, float* C, int64_t ldc,
                                int m, int n, float alpha, float beta, const float* bias, float* C2 = nullptr,
                                float alpha2 = 0.f, float beta2 = 0.f, const float* bias2 = nullptr) {
  const int64_t as = kStridedA ? a_step : MR;
  float acc[MR][NR] = {};  // acc: (MR, NR), the C tile before alpha/beta
  for (int64_t k = 0; k < kc; ++k) {
    const float* a = ap + k * as;
    const float* b = bp + k * NR;
#pragma GCC unroll 8
    for (int i = 0; i < MR; ++i) {
      const float ai = a[i];
#pragma GCC unroll 16
      for (int j = 0; j < NR; ++j) acc[i][j] += ai * b[j];
    }
  }
  const auto write = [&](float* Cd, float al, float be, const float* bi) {
    for (int i = 0; i < m; ++i) {
      float* c = Cd + i * ldc;
      if (be == 0.f) {
        for (int j = 0; j < n; ++j) c[j] = al * acc[i][j];
      } else {
        for (int j = 0; j < n; ++j) c[j] = al * acc[i][j] + be * c[j];
      }
      if (bi)
        for (int j = 0; j < n; ++j) c[j] += bi[j];
    }
  };
  write(C, alpha, beta, bias);
  if (C2) write(C2, alpha2, beta2, bias2);
}

template <int MR, int NR>
void micro_kernel_portable(int64_t kc, const float* ap, const float* bp, float* C, int64_t ldc, int m, int n,
                           float alpha, float beta, const float* bias,
                           const float* /*prefetch: no portable prefetch*/) {
  micro_tile_portable<MR, NR, false>(kc, ap, MR, bp, C, ldc, m, n, alpha, beta, bias);
}

template <int MR, int NR>
void micro_kernel_portable_dual(int64_t kc, const float* ap, const float* bp, const float* /*prefetch*/, int m, int n,
                                int64_t ldc, float* C, float alpha, float beta, const float* bias, float* C2,
                                float alpha2, float beta2, const float* bias2) {
  micro_tile_portable<MR, NR, false>(kc, ap, MR, bp, C, ldc, m, n, alpha, beta, bias, C2, alpha2, beta2, bias2);
}

template <int MR, int NR>
void micro_kernel_portable_strided_a(int64_t kc, const float* ap, int64_t a_step, const float* bp, float* C,
                                     int64_t ldc, int m, int n, float alpha, float beta) {
  micro_tile_portable<MR, NR, true>(kc, ap, a_step, bp, C, ldc, m, n, alpha, beta, nullptr);
}

// The unpacked path for tiny problems (too small to pay for packing or threads). Single-threaded;
// every C element sums k = 0..K-1 in order, except the dot form (A rows and op(B) columns both
// contiguous in k) which keeps LANES partial sums (element k goes to lane k % LANES) combined in
// lane order at the end — fixed by the shape alone, never by the thread count.
template <int LANES>
void gemm_small(Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
  const auto store = [&](float* c, float acc) { *c = beta == 0.f ? alpha * acc : alpha * acc + beta * *c; };
  if (ta == Trans::No && tb == Trans::Yes) {
    for (int64_t i = 0; i < M; ++i) {
      const float* a = A + i * lda;  // a: (K,)
      for (int64_t j = 0; j < N; ++j) {
        const float* b = B + j * ldb;  // b: (K,), row j of B = column j of op(B)
        float lanes[LANES] = {};
        int64_t k = 0;
        for (; k + LANES <= K; k += LANES)
          for (int l = 0; l < LANES; ++l) lanes[l] += a[k + l] * b[k + l];
        for (int l = 0; k < K; ++k, ++l) lanes[l] += a[k] * b[k];
        float acc = 0.f;
        for (int l = 0; l < LANES; ++l) acc += lanes[l];
        store(C + i * ldc + j, acc);
      }
    }
    return;
  }
  // axpy form: a block of one C row accumulates a(i,k)·op(B)[k, j-block] over k in order.
  constexpr int64_t kBlock = 64;
  for (int64_t i = 0; i < M; ++i) {
    for (int64_t j0 = 0; j0 < N; j0 += kBlock) {
      const int64_t nj = std::min(kBlock, N - j0);
      float acc[kBlock] = {};  // acc: (nj,)
      for (int64_t k = 0; k < K; ++k) {
        const float a = ta == Trans::No ? A[i * lda + k] : A[k * lda + i];
        if (tb == Trans::No) {
          const float* b = B + k * ldb + j0;
          for (int64_t j = 0; j < nj; ++j) acc[j] += a * b[j];
        } else {
          for (int64_t j = 0; j < nj; ++j) acc[j] += a * B[(j0 + j) * ldb + k];
        }
      }
      for (int64_t j = 0; j < nj; ++j) store(C + i * ldc + j0 + j, acc[j]);
    }
  }
}

}  // namespace
}  // namespace stacom::gemm_detail
