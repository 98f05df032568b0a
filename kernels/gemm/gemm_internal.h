// kernels/gemm/gemm_internal.h — what the blocked GEMM driver (gemm_driver.cpp) needs from one
// instruction set: its register-tile size, its packing routines and its micro-kernel. Each ISA file
// (gemm_generic.cpp, gemm_avx2.cpp, gemm_avx512.cpp) fills one GemmKernel; the driver, compiled for
// baseline x86-64, only calls through these pointers, so no ISA-specific instruction runs unless
// dispatch chose that ISA.
//
// Packed layouts (BLIS/GotoBLAS style; zero-padded to whole panels so the micro-kernel never
// branches on edges inside its k loop):
//   A block  op(A)[i0 : i0+mc, k0 : k0+kc] → ap: (ceil(mc/MR), kc, MR)   panel p, step k, row r
//   B block  op(B)[k0 : k0+kc, j0 : j0+nc] → bp: (ceil(nc/NR), kc, NR)   panel q, step k, column c
#pragma once

#include <cstddef>
#include <cstdint>
#include <iterator>
#include <span>

#include "kernels/cpu.h"
#include "kernels/gemm.h"
#include "kernels/gemm/gemm_prepacked.h"

namespace stacom::gemm_detail {

// How many floats a micro-kernel call prefetches per k step (one 64-byte line every 4 k steps).
constexpr int64_t kPrefetchFloatsPerK = 4;

struct GemmKernel {
  const char* name;  // e.g. "gemm_f32_avx512_8x48"
  Isa isa;
  int mr, nr;  // register tile: MR rows of C × NR columns
  int kc;      // k-block length: one B micro-panel (kc × NR floats) stays in L1
  int mc;      // rows per A block: one packed A block (mc × kc floats) stays in L2

  // Packs op(A)[i0 : i0+mc, k0 : k0+kc] into ap (layout above).
  void (*pack_a)(Trans ta, const float* A, int64_t lda, int64_t i0, int64_t k0, int64_t mc, int64_t kc, float* ap);
  // Packs op(B)[k0 : k0+kc, j0 : j0+nc] into bp (layout above).
  void (*pack_b)(Trans tb, const float* B, int64_t ldb, int64_t k0, int64_t j0, int64_t kc, int64_t nc, float* bp);
  // C[0:m, 0:n] = alpha · (ap panel · bp panel) + beta · C (+ bias[0:n] on every row when bias is not
  // null, added last), for m ≤ MR, n ≤ NR; C is not read when beta == 0. k runs 0..kc-1 in order, one
  // fused multiply-add per step where the ISA has FMA.
  // prefetch: nullptr, or the start of kPrefetchFloatsPerK·kc floats that a later call will read (the
  // next B panel of a prepacked weight, which otherwise arrives from DRAM line by line while the
  // FMAs wait): the kernel pulls them toward the caches, one 64-byte line every 4 k steps, between
  // its FMAs. A hint only: never changes C.
  void (*micro)(int64_t kc, const float* ap, const float* bp, float* C, int64_t ldc, int m, int n, float alpha,
                float beta, const float* bias, const float* prefetch);
  // micro without the bias and prefetch, with op(A)'s k steps a_step floats apart instead of MR:
  // A[i][k] = ap[k·a_step + i], an A panel read in place from a block that already has that layout
  // (attention's probabilities in its transposed logits block, attention.cpp). Rows i ≥ m are still
  // read (the caller keeps ap[k·a_step + i] inside its buffer for i < MR) and their products thrown
  // away, whatever the values. Same sums in the same order as micro on the packed copy of that panel:
  // the same bits.
  void (*micro_strided_a)(int64_t kc, const float* ap, int64_t a_step, const float* bp, float* C, int64_t ldc, int m,
                          int n, float alpha, float beta);
  // micro with a second destination (one-level Strassen, gemm_strassen.cpp, adds each product to two
  // blocks of C): the tile product P, summed exactly as micro sums it, written as
  // C = alpha·P + beta·C (+ bias) and, when C2 is not null, C2 = alpha2·P + beta2·C2 (+ bias2), both
  // with row stride ldc, masked to m × n. Same bits in C as micro with (alpha, beta, bias).
  void (*micro_dual)(int64_t kc, const float* ap, const float* bp, const float* prefetch, int m, int n, int64_t ldc,
                     float* C, float alpha, float beta, const float* bias, float* C2, float alpha2, float beta2,
                     const float* bias2);
  // Packs (A1 + s2·A2)[0 : mc, 0 : kc] (both not transposed, row stride lda; A2 null: A1 alone, exactly
  // as pack_a) into MR-row panels, the layout of pack_a. Each sum is one rounded addition.
  void (*pack_a_sum)(const float* A1, const float* A2, float s2, int64_t lda, int64_t mc, int64_t kc, float* ap);
  // The unpacked path for tiny problems (gemm_driver.cpp decides when): same contract as gemm_f32.
  void (*small)(Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                const float* B, int64_t ldb, float beta, float* C, int64_t ldc);
};

// The default kernel of each ISA. Call the AVX ones only when isa_supported() says so.
const GemmKernel& gemm_kernel_generic();
const GemmKernel& gemm_kernel_avx2();
const GemmKernel& gemm_kernel_avx512();
// Every tile shape each ISA file provides (the default first), for tests and measurements.
std::span<const GemmKernel> gemm_kernel_variants_generic();
std::span<const GemmKernel> gemm_kernel_variants_avx2();
std::span<const GemmKernel> gemm_kernel_variants_avx512();
// The default kernel for isa, and all of its variants (both throw std::invalid_argument when the CPU
// lacks it).
const GemmKernel& gemm_kernel_for(Isa isa);
std::span<const GemmKernel> gemm_kernel_variants_for(Isa isa);

// The blocked, packed, OpenMP-parallel driver (gemm_driver.cpp).
void gemm_packed(const GemmKernel& kernel, Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha,
                 const float* A, int64_t lda, const float* B, int64_t ldb, float beta, float* C, int64_t ldc);

// The driver's k-block length for a product over K with the kernel's kc (a function of K and kc
// alone): kc, balanced so that the last block is not a sliver, or K itself when K ≤ 1.25·kc.
int64_t k_block_length(int64_t K, int64_t kc);

// An op(B) (K × N) packed ahead of time (gemm_prepacked.h) in the layout the driver packs on the fly:
// for every k-block [k0, k0 + kc) of k_block_length(K, kernel.kc), the NR-column panels of
// pack_b(op(B)[k0 : k0 + kc, 0 : N]) — block at data + k0·n_padded, its panel q at + q·kc·NR.
struct PackedBView {
  const float* data = nullptr;
  int64_t n_padded = 0;  // N rounded up to a multiple of NR
};

// Applied to every C tile right after its last k-block (while the tile is in L1), in this order:
// C += bias[column], then C = act(C) (gemm_strassen_b: the bias with a C block's first product, the
// activation after its last). Elementwise, so it cannot depend on the thread count.
struct TileEpilogue {
  const float* bias = nullptr;  // (N) or nullptr
  GemmActivation act = GemmActivation::None;
};

// C = epilogue(alpha·A·op(B) + beta·C) with op(B) prepacked for `kernel`, A (M, K) not transposed.
// Loop nest, tiles and k-blocks exactly as gemm_packed: bitwise the same C as gemm_packed followed by
// the epilogue, for any thread count.
void gemm_packed_b(const GemmKernel& kernel, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                   const PackedBView& B, float beta, float* C, int64_t ldc, const TileEpilogue& epilogue);

// Threads worth starting for an M × N × K product (1 inside a parallel region), and the calling
// thread's grow-only packed-A buffer (at least `floats` floats, 64-byte aligned; gemm_driver.cpp).
int gemm_threads(int64_t M, int64_t N, int64_t K);
float* thread_pack_a_buffer(size_t floats);

// The epilogue's activation on a finished C tile (m × n at C, row stride ldc), with the serial vector
// kernel of the GEMM kernel's ISA (gemm_driver.cpp).
void apply_tile_activation(const GemmKernel& kernel, GemmActivation act, float* C, int64_t ldc, int m, int n);

// One-level Strassen operands of an op(B) (K × N, K and N even; gemm_strassen.cpp): with kh = K/2,
// nh = N/2 and Bij the (kh × nh) blocks of op(B), operand o of
//   0: B11 + B22   1: B11   2: B12 − B22   3: B21 − B11   4: B22   5: B11 + B12   6: B21 + B22
// (kStrassenOperandSums) is packed at data + o·kh·nh_padded as a PackedBView of a (kh × nh) op(B)
// would be.
struct StrassenBView {
  const float* data = nullptr;
  int64_t kh = 0, nh = 0, nh_padded = 0;
};
// Operand o = block (r1, c1) + s2 · block (r2, c2) of op(B) (r2 < 0: the first block alone); block
// (r, c) = rows r·kh .., columns c·nh ...
struct StrassenOperandSum {
  int r1, c1, r2, c2;
  float s2;
};
constexpr StrassenOperandSum kStrassenOperandSums[] = {{0, 0, 1, 1, 1.f},  {0, 0, -1, 0, 0.f}, {0, 1, 1, 1, -1.f},
                                                       {1, 0, 0, 0, -1.f}, {1, 1, -1, 0, 0.f}, {0, 0, 0, 1, 1.f},
                                                       {1, 0, 1, 1, 1.f}};
constexpr int kStrassenOperands = int(std::size(kStrassenOperandSums));

// C = epilogue(A·op(B) + beta·C) through Strassen's seven products of half size (rows M/2 × depth K/2 ×
// columns N/2) instead of the eight of the plain product, each product added to its one or two blocks
// of C by micro_dual; the rows the halves leave over (an odd last row, or all of them when M/2 < MR)
// take four plain half products from the same operands. The per-element order of operations depends
// on the shape alone: bitwise independent of the thread count (not bitwise equal to gemm_packed_b:
// another summation).
void gemm_strassen_b(const GemmKernel& kernel, int64_t M, const float* A, int64_t lda, const StrassenBView& B,
                     float beta, float* C, int64_t ldc, const TileEpilogue& epilogue);

}  // namespace stacom::gemm_detail
