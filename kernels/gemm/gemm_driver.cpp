// kernels/gemm/gemm_driver.cpp — the cache-blocked, packed GEMM loop nest (GotoBLAS/BLIS order) and
// its OpenMP work split. Compiled for baseline x86-64: the ISA-specific work happens behind the
// GemmKernel pointers.
//
//   for jc over N in blocks of NC:                          (B chunk: kc × nc floats, L3)
//     for pc over K in k-blocks (fixed by K alone):
//       pack op(B)[pc.., jc..] into NR-column panels          — parallel over panels
//       for ic over M in blocks of MC:                      (A block: mc × kc floats, L2)
//         pack op(A)[ic.., pc..] into MR-row panels           — parallel over panels
//         micro-kernel on every (B panel, A panel) tile       — parallel over tiles, B-panel-major
//
// Determinism: every C element is computed by one micro-kernel call per k-block, the k-blocks are
// applied in order (the first with the caller's beta, later ones with beta = 1), and the k-blocks
// depend on K alone. Threads only decide WHICH tiles a thread computes, never how a tile sums, so
// the result is bitwise the same for any thread count.
#include <omp.h>

#include <algorithm>
#include <cstdlib>
#include <new>

#include "kernels/gemm/gemm_internal.h"

namespace stacom::gemm_detail {

namespace {

// A grow-only, 64-byte aligned scratch buffer. One per thread (thread_local below): after the
// first calls it has reached the largest size needed and later GEMMs touch no fresh pages
// (DESIGN.md §10: first-touch page faults are expensive here).
class PackBuffer {
 public:
  PackBuffer() = default;
  PackBuffer(const PackBuffer&) = delete;
  PackBuffer& operator=(const PackBuffer&) = delete;
  ~PackBuffer() { ::operator delete[](data_, std::align_val_t(64)); }

  float* ensure(size_t floats) {
    if (floats > capacity_) {
      ::operator delete[](data_, std::align_val_t(64));
      data_ = nullptr;
      capacity_ = 0;
      data_ = static_cast<float*>(::operator new[](floats * sizeof(float), std::align_val_t(64)));
      capacity_ = floats;
    }
    return data_;
  }

 private:
  float* data_ = nullptr;
  size_t capacity_ = 0;
};

// The calling thread's pack buffers. The packed A block and B chunk are shared by the OpenMP team
// the call starts; a GEMM called from inside another parallel region runs on its own thread with
// that thread's buffers, so concurrent GEMMs never share scratch.
thread_local PackBuffer tls_packed_a;
thread_local PackBuffer tls_packed_b;

constexpr int64_t kColumnsPerChunk = 4096;  // NC, rounded down to a multiple of NR

int64_t ceil_div(int64_t a, int64_t b) { return (a + b - 1) / b; }

// K-block length: the kernel's kc, balanced so the last block is not a sliver (K = 300 → one block
// of 300 rather than 256 + 44 when kc = 256 allows up to 1.25·kc). A function of K alone.
int64_t k_block_length(int64_t K, int64_t kc) {
  if (K <= kc + kc / 4) return K;
  return ceil_div(K, ceil_div(K, kc));
}

// Threads worth starting: about 4 MFLOP per thread or more, else starting the team costs more
// than it saves. Never affects the result, only the speed.
int useful_threads(int64_t M, int64_t N, int64_t K) {
  if (omp_in_parallel()) return 1;
  const double flops = 2.0 * double(M) * double(N) * double(K);
  const int64_t by_work = std::max<int64_t>(1, int64_t(flops / 4e6));
  return int(std::min<int64_t>(omp_get_max_threads(), by_work));
}

}  // namespace

void gemm_packed(const GemmKernel& kernel, Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha,
                 const float* A, int64_t lda, const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
  const int64_t MR = kernel.mr, NR = kernel.nr;
  const int64_t MC = std::max<int64_t>(MR, kernel.mc / MR * MR);
  const int64_t NC = std::max<int64_t>(NR, kColumnsPerChunk / NR * NR);
  const int64_t KC = k_block_length(K, kernel.kc);

  // ap: (ceil(min(MC, M)/MR), KC, MR); bp: (ceil(min(NC, N)/NR), KC, NR)
  float* ap = tls_packed_a.ensure(size_t(ceil_div(std::min(MC, M), MR) * MR * KC));
  float* bp = tls_packed_b.ensure(size_t(ceil_div(std::min(NC, N), NR) * NR * KC));
  const int threads = useful_threads(M, N, K);

#pragma omp parallel num_threads(threads)
  for (int64_t jc = 0; jc < N; jc += NC) {
    const int64_t nc = std::min(NC, N - jc);
    const int64_t b_panels = ceil_div(nc, NR);
    for (int64_t pc = 0; pc < K; pc += KC) {
      const int64_t kc = std::min(KC, K - pc);
      const float beta_block = pc == 0 ? beta : 1.f;  // later k-blocks add onto the earlier ones

#pragma omp for schedule(static)
      for (int64_t q = 0; q < b_panels; ++q)
        kernel.pack_b(tb, B, ldb, pc, jc + q * NR, kc, std::min(NR, nc - q * NR), bp + q * kc * NR);
      // (implicit barrier: every B panel is packed before any tile uses it)

      for (int64_t ic = 0; ic < M; ic += MC) {
        const int64_t mc = std::min(MC, M - ic);
        const int64_t a_panels = ceil_div(mc, MR);
#pragma omp for schedule(static)
        for (int64_t p = 0; p < a_panels; ++p)
          kernel.pack_a(ta, A, lda, ic + p * MR, pc, std::min(MR, mc - p * MR), kc, ap + p * kc * MR);

        // Tiles B-panel-major: a thread's consecutive tiles share one B panel (kept in L1) and walk
        // the A block (in L2). Static schedule: contiguous ranges of tiles per thread.
#pragma omp for schedule(static)
        for (int64_t t = 0; t < b_panels * a_panels; ++t) {
          const int64_t q = t / a_panels, p = t % a_panels;
          kernel.micro(kc, ap + p * kc * MR, bp + q * kc * NR, C + (ic + p * MR) * ldc + jc + q * NR, ldc,
                       int(std::min(MR, mc - p * MR)), int(std::min(NR, nc - q * NR)), alpha, beta_block);
        }
        // (implicit barrier: the A block is repacked only after every tile that reads it is done)
      }
    }
  }
}

}  // namespace stacom::gemm_detail
