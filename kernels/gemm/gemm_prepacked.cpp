// kernels/gemm/gemm_prepacked.cpp — packing op(B) once (PrepackedB) and the GEMM that reads the
// packed panels with a fused bias/activation epilogue (gemm_prepacked.h).
#include "kernels/gemm/gemm_prepacked.h"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/gemm/gemm_internal.h"

namespace stacom {

namespace {

// The tile shape for a weight N columns wide: among the ISA's micro-kernels with the default's MR and
// kc, the one whose NR pads N least (ties: the earlier in the list, the default first). Every such
// kernel makes the same k-blocks and sums each element over k in the same order, so the choice
// changes no bit of C (tests/kernels/test_gemm_prepacked.cpp), only the padded columns that are
// computed and thrown away: N = 512 and 1024, most of the velocity network's weights, waste 1/32
// of their multiply-adds in the default 48-wide panels and none in 32-wide ones.
// Strassen's operands (N/2 wide) break ties toward the narrowest panel instead: its products have half
// the rows, and the micro-kernels prefetch the next B panel a 4·kc-float slice per A panel
// (gemm_internal.h), which with 64 rows (8 panels of 8) covers a 32-wide panel but not a 48-wide one.
const gemm_detail::GemmKernel& kernel_for_width(Isa isa, int64_t N, GemmAlgorithm algorithm) {
  const gemm_detail::GemmKernel& base = gemm_detail::gemm_kernel_for(isa);
  const gemm_detail::GemmKernel* best = &base;
  const auto padded = [N](const gemm_detail::GemmKernel& k) { return (N + k.nr - 1) / k.nr * k.nr; };
  for (const gemm_detail::GemmKernel& k : gemm_detail::gemm_kernel_variants_for(isa)) {
    if (k.mr != base.mr || k.kc != base.kc) continue;
    const bool narrower_tie = algorithm == GemmAlgorithm::Strassen && padded(k) == padded(*best) && k.nr < best->nr;
    if (padded(k) < padded(*best) || narrower_tie) best = &k;
  }
  return *best;
}

// The width the kernel is chosen for: N, or Strassen's operand width N/2.
int64_t panel_width(int64_t N, GemmAlgorithm algorithm) { return algorithm == GemmAlgorithm::Strassen ? N / 2 : N; }

}  // namespace

PrepackedB PrepackedB::pack(Isa isa, Trans tb, const float* B, int64_t ldb, int64_t K, int64_t N,
                            GemmAlgorithm algorithm) {
  if (K <= 0 || N <= 0)
    throw std::invalid_argument("PrepackedB::pack: need K > 0 and N > 0, got K=" + std::to_string(K) +
                                " N=" + std::to_string(N));
  const bool strassen = algorithm == GemmAlgorithm::Strassen;
  if (strassen && (K % 2 != 0 || N % 2 != 0))
    throw std::invalid_argument("PrepackedB::pack: Strassen needs K and N even, got K=" + std::to_string(K) +
                                " N=" + std::to_string(N));
  const gemm_detail::GemmKernel& kernel = kernel_for_width(isa, panel_width(N, algorithm), algorithm);
  const int64_t stored_cols = tb == Trans::No ? N : K;
  if (!B) throw std::invalid_argument("PrepackedB::pack: B is null");
  if (ldb < stored_cols)
    throw std::invalid_argument("PrepackedB::pack: ldb=" + std::to_string(ldb) + " is less than the " +
                                std::to_string(stored_cols) + " columns of the stored B");
  PrepackedB p;
  p.kernel_ = &kernel;
  p.algorithm_ = algorithm;
  p.k_ = K;
  p.n_ = N;
  const int64_t kp = strassen ? K / 2 : K, np = panel_width(N, algorithm);  // one packed operand: kp × np
  p.n_padded_ = (np + kernel.nr - 1) / kernel.nr * kernel.nr;
  const int64_t operands = strassen ? gemm_detail::kStrassenOperands : 1;
  p.panels_ = Tensor({operands * kp * p.n_padded_});
  // The driver's k-blocks (gemm_internal.h PackedBView): block [k0, k0 + kc) at k0·n_padded.
  const int64_t KC = gemm_detail::k_block_length(kp, kernel.kc);
  const auto pack_operand = [&](Trans t, const float* src, int64_t ld, float* dst) {
    for (int64_t k0 = 0; k0 < kp; k0 += KC) {
      const int64_t kc = std::min(KC, kp - k0);
      kernel.pack_b(t, src, ld, k0, 0, kc, np, dst + k0 * p.n_padded_);
    }
  };
  if (!strassen) {
    pack_operand(tb, B, ldb, p.panels_.data());
    return p;
  }
  // Strassen's operands (gemm_internal.h StrassenBView, kStrassenOperandSums), each a sum of two
  // (kh × nh) blocks of op(B) formed in float in B's own storage order (so that both reads run along
  // stored rows), then packed.
  // Trans::No: B (K, N), a block is (kh, nh) at B + r·kh·ldb + c·nh. Trans::Yes: B (N, K) holds op(B)ᵀ,
  // block (r, c) of op(B) is the (nh, kh) block at B + c·nh·ldb + r·kh.
  const bool plain = tb == Trans::No;
  const int64_t rows = plain ? kp : np, cols = plain ? np : kp;  // the stored block's shape
  const auto block_at = [&](int r, int c) { return plain ? B + r * kp * ldb + c * np : B + c * np * ldb + r * kp; };
  std::vector<float> block(size_t(rows * cols));  // block: (rows, cols), stored like B
  for (int o = 0; o < gemm_detail::kStrassenOperands; ++o) {
    const gemm_detail::StrassenOperandSum& sm = gemm_detail::kStrassenOperandSums[o];
    const float* x = block_at(sm.r1, sm.c1);
    const float* y = sm.r2 >= 0 ? block_at(sm.r2, sm.c2) : nullptr;
    for (int64_t i = 0; i < rows; ++i)
      for (int64_t j = 0; j < cols; ++j)
        block[size_t(i * cols + j)] = y ? x[i * ldb + j] + sm.s2 * y[i * ldb + j] : x[i * ldb + j];
    pack_operand(tb, block.data(), cols, p.panels_.data() + o * kp * p.n_padded_);
  }
  return p;
}

PrepackedB PrepackedB::linear_weight(const float* W, int64_t out, int64_t in, GemmAlgorithm algorithm) {
  return pack(active_isa(), Trans::Yes, W, in, in, out, algorithm);
}

GemmAlgorithm PrepackedB::fastest_algorithm(int64_t K, int64_t N) {
  static const bool disabled = [] {
    const char* v = std::getenv("STACOM_STRASSEN");
    return v && std::string(v) == "0";
  }();
  if (disabled || K % 2 != 0 || N % 2 != 0 || K < 512 || N < 512) return GemmAlgorithm::Classic;
  return GemmAlgorithm::Strassen;
}

const char* PrepackedB::kernel_name_for(Isa isa, int64_t N, GemmAlgorithm algorithm) {
  return kernel_for_width(isa, panel_width(N, algorithm), algorithm).name;
}

const char* PrepackedB::kernel_name() const { return kernel_ ? kernel_->name : "(empty)"; }

void gemm_f32_prepacked(int64_t M, int64_t K, const float* A, int64_t lda, const PrepackedB& B, float beta, float* C,
                        int64_t ldc, const float* bias, GemmActivation act) {
  const auto fail = [](const std::string& what) { throw std::invalid_argument("gemm_f32_prepacked: " + what); };
  if (B.empty()) fail("B was never packed");
  if (K != B.k()) fail("K=" + std::to_string(K) + " but B was packed with K=" + std::to_string(B.k()));
  if (M < 0) fail("negative M=" + std::to_string(M));
  if (lda < K) fail("lda=" + std::to_string(lda) + " is less than K=" + std::to_string(K));
  if (ldc < B.n()) fail("ldc=" + std::to_string(ldc) + " is less than N=" + std::to_string(B.n()));
  if (M == 0) return;
  if (!A || !C) fail("A or C is null");
  gemm_detail::TileEpilogue epilogue;
  epilogue.bias = bias;
  epilogue.act = act;
  if (B.algorithm() == GemmAlgorithm::Strassen) {
    const gemm_detail::StrassenBView view{B.panels(), K / 2, B.n() / 2, B.n_padded()};
    gemm_detail::gemm_strassen_b(*B.kernel(), M, A, lda, view, beta, C, ldc, epilogue);
    return;
  }
  gemm_detail::gemm_packed_b(*B.kernel(), M, B.n(), K, 1.f, A, lda, gemm_detail::PackedBView{B.panels(), B.n_padded()},
                             beta, C, ldc, epilogue);
}

}  // namespace stacom
