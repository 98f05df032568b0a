// kernels/gemm/gemm_driver.cpp — the cache-blocked, packed GEMM loop nest (GotoBLAS/BLIS order) and
// its OpenMP work split. Compiled for baseline x86-64: the ISA-specific work happens behind the
// GemmKernel pointers.
//
// Threads: C is cut into a grid of tm × tn blocks on whole-tile boundaries, one block per thread.
// Each thread packs the A rows and B columns its block needs into its own buffers and runs the
// loop nest below alone, so a GEMM has no barrier except the end of the parallel region (on a
// loaded machine every barrier can cost a scheduler time slice). The price is that A is packed tn
// times and B tm times; choose_grid() weighs that against load balance.
//
// Loop nest of one block (rows m0..m1, columns n0..n1):
//   for jc over the columns in chunks of NC:                  (B chunk: kc × nc floats, L2/L3)
//     for pc over K in k-blocks (fixed by K alone):
//       pack op(B)[pc.., jc..] into NR-column panels (or point into a PrepackedB's panels)
//       for ic over the rows in blocks of MC:                  (A block: mc × kc floats, L2)
//         pack op(A)[ic.., pc..] into MR-row panels
//         micro-kernel on every (B panel, A panel) tile, B panel outer (it stays in L1/L2 while
//         the A panels stream); the last k-block adds the bias, then the tile's activation runs
//
// Determinism: every C element is computed by one micro-kernel call per k-block, the k-blocks are
// applied in order (the first with the caller's beta, later ones with beta = 1), the k-blocks
// depend on K alone and the tile grid on (M, N, MR, NR) alone. Threads only decide WHICH tiles a
// thread computes, never how a tile sums, so the result is bitwise the same for any thread count.
#include <omp.h>

#include <algorithm>
#include <cstdlib>
#include <new>

#include "kernels/gemm/gemm_internal.h"
#include "kernels/ops/activation.h"

namespace stacom::gemm_detail {

namespace {

// A grow-only, 64-byte aligned scratch buffer. One per thread (thread_local below): after the
// first calls it has reached the largest size needed and later GEMMs touch no fresh pages
// (docs/ARCHITECTURE.md §10: first-touch page faults are expensive here).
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

// Each thread's pack buffers (OpenMP's worker threads persist between parallel regions, and with
// them these buffers). Per-thread scratch, never shared: concurrent GEMMs cannot collide.
thread_local PackBuffer tls_packed_a;
thread_local PackBuffer tls_packed_b;

constexpr int64_t kColumnsPerChunk = 4096;  // NC, rounded down to a multiple of NR

int64_t ceil_div(int64_t a, int64_t b) { return (a + b - 1) / b; }

// [begin, end) of part i when n items are cut into `parts` nearly equal contiguous parts.
int64_t part_begin(int64_t n, int64_t parts, int64_t i) { return n * i / parts; }

struct Grid {
  int64_t tm = 1, tn = 1;  // thread blocks along M and N
};

// The tm × tn (tm·tn ≤ threads) split with the least estimated time of the slowest thread:
// its tiles' FMAs at 32 a cycle plus its packing at about 0.7 cycles an element (measured order of
// magnitude on AVX-512; the estimate only ranks the candidates). With B prepacked only A is packed.
Grid choose_grid(int threads, int64_t m_panels, int64_t n_panels, int64_t MR, int64_t NR, int64_t K, bool b_prepacked) {
  Grid best;
  double best_cost = -1;
  for (int64_t tm = 1; tm <= threads; ++tm) {
    const int64_t tn = threads / tm;
    if (tm > m_panels || tn > n_panels) continue;
    const double rows = double(ceil_div(m_panels, tm) * MR), cols = double(ceil_div(n_panels, tn) * NR);
    const double cost = rows * cols * double(K) / 32.0 + 0.7 * (rows + (b_prepacked ? 0.0 : cols)) * double(K);
    if (best_cost < 0 || cost < best_cost) {
      best_cost = cost;
      best = {tm, tn};
    }
  }
  return best;
}

// Where op(B) comes from: packed here per k-block into the thread's buffer (B non-null), or
// already packed (prepacked.data non-null).
struct BSource {
  Trans tb = Trans::No;
  const float* B = nullptr;
  int64_t ldb = 0;
  PackedBView prepacked;
};

// The loop nest of the file comment for the C block rows [m0, m1) × columns [n0, n1), on the
// calling thread with its own buffers. m0 and n0 are multiples of MR and NR. The epilogue (if any)
// runs on each tile after its last k-block.
void gemm_block(const GemmKernel& kernel, Trans ta, int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K,
                float alpha, const float* A, int64_t lda, const BSource& src, float beta, float* C, int64_t ldc,
                const TileEpilogue* epilogue) {
  const int64_t MR = kernel.mr, NR = kernel.nr;
  const int64_t MC = std::max<int64_t>(MR, kernel.mc / MR * MR);
  const int64_t NC = std::max<int64_t>(NR, kColumnsPerChunk / NR * NR);
  const int64_t KC = k_block_length(K, kernel.kc);
  const int64_t rows = m1 - m0, cols = n1 - n0;
  const bool prepacked = src.prepacked.data != nullptr;
  // ap: (ceil(min(MC, rows)/MR), KC, MR); bp: (ceil(min(NC, cols)/NR), KC, NR) when packed here
  float* ap = tls_packed_a.ensure(size_t(ceil_div(std::min(MC, rows), MR) * MR * KC));
  float* bp_own = prepacked ? nullptr : tls_packed_b.ensure(size_t(ceil_div(std::min(NC, cols), NR) * NR * KC));

  for (int64_t jc = n0; jc < n1; jc += NC) {
    const int64_t nc = std::min(NC, n1 - jc);
    const int64_t b_panels = ceil_div(nc, NR);
    for (int64_t pc = 0; pc < K; pc += KC) {
      const int64_t kc = std::min(KC, K - pc);
      const float beta_block = pc == 0 ? beta : 1.f;  // later k-blocks add onto the earlier ones
      const bool last_block = pc + kc == K;
      const float* bp = bp_own;
      if (prepacked)
        bp = src.prepacked.data + pc * src.prepacked.n_padded + (jc / NR) * kc * NR;
      else
        kernel.pack_b(src.tb, src.B, src.ldb, pc, jc, kc, nc, bp_own);
      // A prepacked weight is read once per GEMM, from DRAM (a network's weights do not fit the caches):
      // while the A panels run on B panel q, the micro-kernels prefetch the panel that comes next in
      // this loop nest, a 4·kc-float slice per A panel (gemm_internal.h), so it is in cache when its
      // turn comes. Panels packed here were just written and are in cache already.
      const auto next_panel = [&](int64_t ic, int64_t q) -> const float* {
        if (!prepacked) return nullptr;
        if (q + 1 < b_panels) return bp + (q + 1) * kc * NR;
        if (ic + MC < m1) return bp;
        if (pc + kc < K) {
          const int64_t kc_next = std::min(KC, K - pc - kc);
          return src.prepacked.data + (pc + kc) * src.prepacked.n_padded + (jc / NR) * kc_next * NR;
        }
        if (jc + NC < n1) return src.prepacked.data + ((jc + NC) / NR) * KC * NR;  // its first k-block
        return nullptr;
      };
      const int64_t prefetching_panels = NR / kPrefetchFloatsPerK;  // A panels that together cover a B panel
      for (int64_t ic = m0; ic < m1; ic += MC) {
        const int64_t mc = std::min(MC, m1 - ic);
        const int64_t a_panels = ceil_div(mc, MR);
        kernel.pack_a(ta, A, lda, ic, pc, mc, kc, ap);
        for (int64_t q = 0; q < b_panels; ++q) {
          const float* next = next_panel(ic, q);
          for (int64_t p = 0; p < a_panels; ++p) {
            float* c = C + (ic + p * MR) * ldc + jc + q * NR;
            const int m = int(std::min(MR, mc - p * MR)), n = int(std::min(NR, nc - q * NR));
            const float* pf = next && p < prefetching_panels ? next + p * kPrefetchFloatsPerK * kc : nullptr;
            const float* bias = last_block && epilogue && epilogue->bias ? epilogue->bias + jc + q * NR : nullptr;
            kernel.micro(kc, ap + p * kc * MR, bp + q * kc * NR, c, ldc, m, n, alpha, beta_block, bias, pf);
            if (last_block && epilogue && epilogue->act != GemmActivation::None)
              apply_tile_activation(kernel, epilogue->act, c, ldc, m, n);
          }
        }
      }
    }
  }
}

// Runs gemm_block over the thread grid (see the file comment).
void run_grid(const GemmKernel& kernel, Trans ta, int64_t M, int64_t N, int64_t K, float alpha, const float* A,
              int64_t lda, const BSource& src, float beta, float* C, int64_t ldc, const TileEpilogue* epilogue) {
  const int64_t MR = kernel.mr, NR = kernel.nr;
  const int64_t m_panels = ceil_div(M, MR), n_panels = ceil_div(N, NR);
  const int threads = gemm_threads(M, N, K);
  const bool prepacked = src.prepacked.data != nullptr;
  const Grid grid = threads == 1 ? Grid{} : choose_grid(threads, m_panels, n_panels, MR, NR, K, prepacked);
  const int64_t blocks = grid.tm * grid.tn;

  const auto run = [&](int64_t b) {
    const int64_t bi = b / grid.tn, bj = b % grid.tn;
    const int64_t m0 = part_begin(m_panels, grid.tm, bi) * MR,
                  m1 = std::min(M, part_begin(m_panels, grid.tm, bi + 1) * MR);
    const int64_t n0 = part_begin(n_panels, grid.tn, bj) * NR,
                  n1 = std::min(N, part_begin(n_panels, grid.tn, bj + 1) * NR);
    if (m0 < m1 && n0 < n1) gemm_block(kernel, ta, m0, m1, n0, n1, K, alpha, A, lda, src, beta, C, ldc, epilogue);
  };
  if (blocks == 1) {
    run(0);
    return;
  }
  // If OpenMP gives fewer threads than asked, the loop still covers every block.
#pragma omp parallel num_threads(int(blocks))
  for (int64_t b = omp_get_thread_num(); b < blocks; b += omp_get_num_threads()) run(b);
}

}  // namespace

// Threads worth starting: about 4 MFLOP per thread or more, else starting the team costs more
// than it saves. Never affects the result, only the speed.
int gemm_threads(int64_t M, int64_t N, int64_t K) {
  if (omp_in_parallel()) return 1;
  const double flops = 2.0 * double(M) * double(N) * double(K);
  const int64_t by_work = std::max<int64_t>(1, int64_t(flops / 4e6));
  return int(std::min<int64_t>(omp_get_max_threads(), by_work));
}

float* thread_pack_a_buffer(size_t floats) { return tls_packed_a.ensure(floats); }

// Runs the serial vector kernel of the GEMM kernel's ISA (no nested OpenMP region per tile).
void apply_tile_activation(const GemmKernel& kernel, GemmActivation act, float* C, int64_t ldc, int m, int n) {
  if (act != GemmActivation::GeluErf) return;
  for (int i = 0; i < m; ++i) {
    float* c = C + i * ldc;  // c: (n)
    if (kernel.isa == Isa::Avx512)
      activation_forward_f32_avx512(Activation::GeluErf, c, n, c);
    else if (kernel.isa == Isa::Avx2)
      activation_forward_f32_avx2(Activation::GeluErf, c, n, c);
    else
      activation_forward_f32(Isa::Generic, Activation::GeluErf, c, n, c);
  }
}

int64_t k_block_length(int64_t K, int64_t kc) {
  // K = 600 with kc = 512 → one block of 600 rather than 512 + 88 (up to 1.25·kc in one block).
  if (K <= kc + kc / 4) return K;
  return ceil_div(K, ceil_div(K, kc));
}

void gemm_packed(const GemmKernel& kernel, Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha,
                 const float* A, int64_t lda, const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
  BSource src;
  src.tb = tb;
  src.B = B;
  src.ldb = ldb;
  run_grid(kernel, ta, M, N, K, alpha, A, lda, src, beta, C, ldc, nullptr);
}

void gemm_packed_b(const GemmKernel& kernel, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                   const PackedBView& B, float beta, float* C, int64_t ldc, const TileEpilogue& epilogue) {
  BSource src;
  src.prepacked = B;
  const bool any = epilogue.bias != nullptr || epilogue.act != GemmActivation::None;
  run_grid(kernel, Trans::No, M, N, K, alpha, A, lda, src, beta, C, ldc, any ? &epilogue : nullptr);
}

}  // namespace stacom::gemm_detail
