// kernels/gemm/gemm_strassen.cpp — one level of Strassen's algorithm over a prepacked op(B): seven
// products of half size instead of the plain product's eight, 12.5 % fewer multiply-adds.
//
// With A = [A11 A12; A21 A22] (M/2 × K/2 blocks), op(B) = [B11 B12; B21 B22] (K/2 × N/2) and C likewise
// (Strassen 1969; the signs as in Golub & Van Loan, Matrix Computations, §1.3.11):
//   M1 = (A11 + A22)(B11 + B22)   → C11 += M1, C22 += M1
//   M2 = (A21 + A22) B11          → C21 += M2, C22 −= M2
//   M3 = A11 (B12 − B22)          → C12 += M3, C22 += M3
//   M4 = A22 (B21 − B11)          → C11 += M4, C21 += M4
//   M5 = (A11 + A12) B22          → C11 −= M5, C12 += M5
//   M6 = (A21 − A11)(B11 + B12)   → C22 += M6
//   M7 = (A12 − A22)(B21 + B22)   → C11 += M7
// B's seven operands (the sums on the right) are formed and packed once, with the weight (PrepackedB,
// GemmAlgorithm::Strassen). A's sums are formed while its panels are packed (GemmKernel::pack_a_sum),
// and each product goes from the registers straight into its one or two blocks of C
// (GemmKernel::micro_dual): the extra traffic is 12 quarter-block C updates instead of 4 and the A
// reads of the sums (about 3× A's size), no pass over a whole matrix. This is the "ABC"
// arrangement of Huang, Smith, Henry & van de Geijn, "Strassen's Algorithm Reloaded" (SC16): the
// additions folded into packing and the micro-kernel rather than done as separate matrix passes.
//
// The gain falls short of the 8/7 the multiply-adds promise by the A sums, the second C update and the
// half as deep k loops; it was measured for the velocity network's shapes only (stacom-bench strassen_*
// and velocity_forward, figures in benchmarks/README.md), so PrepackedB::fastest_algorithm takes
// Strassen for K and N of 512 and more.
//
// Accuracy: each element of C is a signed sum of up to four of the products, themselves k-sums of
// rounded sums of A and B entries, so the error grows with those sums' magnitudes (Higham, Accuracy
// and Stability of Numerical Algorithms, ch. 23, for the normwise bound). Measured against a double
// reference on the network's shapes: 1.4-2.2× the classic path's max error, about 1e-6 of max|C|
// (tests/kernels/test_gemm_strassen.cpp); the full-size velocity forward against PyTorch, 1.10e-6 of
// max|ref| (Classic 1.21e-6; the parity bound is 1e-4).
//
// Order of operations: a C block receives its products in the fixed order of kStrassenTerms, each
// over the k-blocks in order; the first contribution applies the caller's beta and the bias, the last
// the activation. Threads split the columns of the half-width blocks and never change how an element
// sums: bitwise independent of the thread count.
#include <omp.h>

#include <algorithm>
#include <iterator>

#include "kernels/gemm/gemm_internal.h"

namespace stacom::gemm_detail {

namespace {

// One product: P = (A[a1] + sa·A[a2])·operand(op), added as s1·P to C[d1] and s2·P to C[d2]. A block
// index is (row block, column half); row block −1 for a2 or d2: none.
struct Term {
  int a1_r, a1_c, a2_r, a2_c;
  float sa;
  int op;
  int d1_r, d1_c;
  float s1;
  int d2_r, d2_c;
  float s2;
};

// Strassen's seven (file comment), in the order each C block receives them.
constexpr Term kStrassenTerms[] = {
    {0, 0, 1, 1, 1.f, 0, 0, 0, 1.f, 1, 1, 1.f},    // M1 = (A11 + A22)(B11 + B22)
    {1, 0, 1, 1, 1.f, 1, 1, 0, 1.f, 1, 1, -1.f},   // M2 = (A21 + A22) B11
    {0, 0, -1, 0, 0.f, 2, 0, 1, 1.f, 1, 1, 1.f},   // M3 = A11 (B12 − B22)
    {1, 1, -1, 0, 0.f, 3, 0, 0, 1.f, 1, 0, 1.f},   // M4 = A22 (B21 − B11)
    {0, 0, 0, 1, 1.f, 4, 0, 0, -1.f, 0, 1, 1.f},   // M5 = (A11 + A12) B22
    {1, 0, 0, 0, -1.f, 5, 1, 1, 1.f, -1, 0, 0.f},  // M6 = (A21 − A11)(B11 + B12)
    {0, 1, 1, 1, -1.f, 6, 0, 0, 1.f, -1, 0, 0.f},  // M7 = (A12 − A22)(B21 + B22)
};

// The plain product of one row block [a1 a2] from the same operands (B11 = op 1, B22 = op 4,
// B12 = op 2 + op 4, B21 = op 3 + op 1):
//   C[·, left]  = (a1 + a2)·B11 + a2·(B21 − B11) = a1·B11 + a2·B21
//   C[·, right] = a1·(B12 − B22) + (a1 + a2)·B22 = a1·B12 + a2·B22
// Rows that Strassen's halves leave over (an odd M, or M too small to halve) take these four.
constexpr Term kPlainTerms[] = {
    {0, 0, 0, 1, 1.f, 1, 0, 0, 1.f, -1, 0, 0.f},
    {0, 1, -1, 0, 0.f, 3, 0, 0, 1.f, -1, 0, 0.f},
    {0, 0, -1, 0, 0.f, 2, 0, 1, 1.f, -1, 0, 0.f},
    {0, 0, 0, 1, 1.f, 4, 0, 1, 1.f, -1, 0, 0.f},
};

int64_t ceil_div(int64_t a, int64_t b) { return (a + b - 1) / b; }

// Whether term t is the first (or the last) of terms[0..n) to write C block (r, c).
bool first_for(const Term* terms, int t, int r, int c) {
  for (int u = 0; u < t; ++u)
    if ((terms[u].d1_r == r && terms[u].d1_c == c) || (terms[u].d2_r == r && terms[u].d2_c == c)) return false;
  return true;
}
bool last_for(const Term* terms, int n, int t, int r, int c) {
  for (int u = t + 1; u < n; ++u)
    if ((terms[u].d1_r == r && terms[u].d1_c == c) || (terms[u].d2_r == r && terms[u].d2_c == c)) return false;
  return true;
}

struct Problem {
  const GemmKernel* kernel;
  const float* A;
  int64_t lda;
  const StrassenBView* B;
  float beta;
  float* C;
  int64_t ldc;
  const TileEpilogue* epilogue;
};

// Runs terms[0..n) on the row blocks starting at rows row0[0], row0[1] (rows each) and on the B panels
// [q0, q1) of every operand, with ap as the packed-A buffer.
void run_terms(const Problem& pr, const Term* terms, int n_terms, const int64_t row0[2], int64_t rows, int64_t q0,
               int64_t q1, float* ap) {
  const GemmKernel& kernel = *pr.kernel;
  const StrassenBView& B = *pr.B;
  const int64_t MR = kernel.mr, NR = kernel.nr, kh = B.kh, nh = B.nh;
  const int64_t KC = k_block_length(kh, kernel.kc);
  const int64_t a_panels = ceil_div(rows, MR);
  const TileEpilogue* ep = pr.epilogue;
  const GemmActivation act = ep ? ep->act : GemmActivation::None;
  const auto operand = [&](int op, int64_t pc) { return B.data + op * kh * B.nh_padded + pc * B.nh_padded; };
  for (int t = 0; t < n_terms; ++t) {
    const Term& tm = terms[t];
    const float* a1 = pr.A + row0[tm.a1_r] * pr.lda + tm.a1_c * kh;
    const float* a2 = tm.a2_r >= 0 ? pr.A + row0[tm.a2_r] * pr.lda + tm.a2_c * kh : nullptr;
    const bool first1 = first_for(terms, t, tm.d1_r, tm.d1_c), last1 = last_for(terms, n_terms, t, tm.d1_r, tm.d1_c);
    const bool dual = tm.d2_r >= 0;
    const bool first2 = dual && first_for(terms, t, tm.d2_r, tm.d2_c);
    const bool last2 = dual && last_for(terms, n_terms, t, tm.d2_r, tm.d2_c);
    for (int64_t pc = 0; pc < kh; pc += KC) {
      const int64_t kc = std::min(KC, kh - pc);
      const bool first_block = pc == 0, last_block = pc + kc == kh;
      kernel.pack_a_sum(a1 + pc, a2 ? a2 + pc : nullptr, tm.sa, pr.lda, rows, kc, ap);
      const float* bp = operand(tm.op, pc);
      // The B panel that comes after panel q (prefetched while q runs, as gemm_driver.cpp does), and
      // its floats (its k-block may be shorter than this one).
      struct Next {
        const float* panel;
        int64_t floats;
      };
      const auto next_panel = [&](int64_t q) -> Next {
        if (q + 1 < q1) return {bp + (q + 1) * kc * NR, kc * NR};
        if (pc + kc < kh) {
          const int64_t kc_next = std::min(KC, kh - pc - kc);
          return {operand(tm.op, pc + kc) + q0 * kc_next * NR, kc_next * NR};
        }
        if (t + 1 < n_terms) return {operand(terms[t + 1].op, 0) + q0 * std::min(KC, kh) * NR, std::min(KC, kh) * NR};
        return {nullptr, 0};
      };
      const int64_t slice = kPrefetchFloatsPerK * kc;  // what one micro-kernel call prefetches
      for (int64_t q = q0; q < q1; ++q) {
        const Next next = next_panel(q);
        const int n = int(std::min(NR, nh - q * NR));
        const int64_t col = q * NR;
        const float* bias1 = first1 && first_block && ep && ep->bias ? ep->bias + tm.d1_c * nh + col : nullptr;
        const float* bias2 = first2 && first_block && ep && ep->bias ? ep->bias + tm.d2_c * nh + col : nullptr;
        const float beta1 = first1 && first_block ? pr.beta : 1.f, beta2 = first2 && first_block ? pr.beta : 1.f;
        for (int64_t p = 0; p < a_panels; ++p) {
          const int m = int(std::min(MR, rows - p * MR));
          float* c1 = pr.C + (row0[tm.d1_r] + p * MR) * pr.ldc + tm.d1_c * nh + col;
          float* c2 = dual ? pr.C + (row0[tm.d2_r] + p * MR) * pr.ldc + tm.d2_c * nh + col : nullptr;
          // A panels 0, 1, ... each pull one slice of the next panel, while the slice lies inside it.
          const float* pf = next.panel && (p + 1) * slice <= next.floats ? next.panel + p * slice : nullptr;
          kernel.micro_dual(kc, ap + p * kc * MR, bp + q * kc * NR, pf, m, n, pr.ldc, c1, tm.s1, beta1, bias1, c2,
                            tm.s2, beta2, bias2);
          if (last_block && act != GemmActivation::None) {
            if (last1) apply_tile_activation(kernel, act, c1, pr.ldc, m, n);
            if (last2) apply_tile_activation(kernel, act, c2, pr.ldc, m, n);
          }
        }
      }
    }
  }
}

}  // namespace

void gemm_strassen_b(const GemmKernel& kernel, int64_t M, const float* A, int64_t lda, const StrassenBView& B,
                     float beta, float* C, int64_t ldc, const TileEpilogue& epilogue) {
  if (M <= 0) return;
  const int64_t MR = kernel.mr, NR = kernel.nr;
  // Halves of fewer rows than a register tile would run mostly empty tiles: then every row takes the
  // four plain half products.
  const int64_t mh = M / 2 >= MR ? M / 2 : 0;
  const int64_t rest = M - 2 * mh;
  const int64_t n_panels = ceil_div(B.nh, NR);
  const int64_t KC = k_block_length(B.kh, kernel.kc);
  const bool any = epilogue.bias != nullptr || epilogue.act != GemmActivation::None;
  const Problem pr{&kernel, A, lda, &B, beta, C, ldc, any ? &epilogue : nullptr};
  const int threads = int(std::min<int64_t>(gemm_threads(M, 2 * B.nh, 2 * B.kh), n_panels));

  const auto run = [&](int64_t part, int64_t parts) {
    const int64_t q0 = n_panels * part / parts, q1 = n_panels * (part + 1) / parts;
    if (q0 >= q1) return;
    float* ap = thread_pack_a_buffer(size_t(ceil_div(std::max(mh, rest), MR) * MR * KC));
    if (mh > 0) {
      const int64_t row0[2] = {0, mh};
      run_terms(pr, kStrassenTerms, int(std::size(kStrassenTerms)), row0, mh, q0, q1, ap);
    }
    if (rest > 0) {
      const int64_t row0[2] = {2 * mh, 2 * mh};
      run_terms(pr, kPlainTerms, int(std::size(kPlainTerms)), row0, rest, q0, q1, ap);
    }
  };
  if (threads <= 1) {
    run(0, 1);
    return;
  }
#pragma omp parallel num_threads(threads)
  for (int64_t part = omp_get_thread_num(); part < threads; part += omp_get_num_threads()) run(part, threads);
}

}  // namespace stacom::gemm_detail
