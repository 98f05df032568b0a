// kernels/gemm/gemm_prepacked.cpp — packing op(B) once (PrepackedB) and the GEMM that reads the
// packed panels with a fused bias/activation epilogue (gemm_prepacked.h).
#include "kernels/gemm/gemm_prepacked.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "kernels/gemm/gemm_internal.h"

namespace stacom {

namespace {

// The tile shape for a weight N columns wide: among the ISA's micro-kernels with the default's MR and
// kc, the one whose NR pads N least (ties: the earlier in the list, the default first). Every such
// kernel makes the same k-blocks and sums each element over k in the same order, so the choice
// changes no bit of C (tests/kernels/test_gemm_prepacked.cpp), only the padded columns that are
// computed and thrown away: N = 512 and 1024, most of the velocity network's weights, waste 1/32
// of their multiply-adds in the default 48-wide panels and none in 32-wide ones.
const gemm_detail::GemmKernel& kernel_for_width(Isa isa, int64_t N) {
  const gemm_detail::GemmKernel& base = gemm_detail::gemm_kernel_for(isa);
  const gemm_detail::GemmKernel* best = &base;
  const auto padded = [N](const gemm_detail::GemmKernel& k) { return (N + k.nr - 1) / k.nr * k.nr; };
  for (const gemm_detail::GemmKernel& k : gemm_detail::gemm_kernel_variants_for(isa))
    if (k.mr == base.mr && k.kc == base.kc && padded(k) < padded(*best)) best = &k;
  return *best;
}

}  // namespace

PrepackedB PrepackedB::pack(Isa isa, Trans tb, const float* B, int64_t ldb, int64_t K, int64_t N) {
  const gemm_detail::GemmKernel& kernel = kernel_for_width(isa, N);
  if (K <= 0 || N <= 0)
    throw std::invalid_argument("PrepackedB::pack: need K > 0 and N > 0, got K=" + std::to_string(K) +
                                " N=" + std::to_string(N));
  const int64_t stored_cols = tb == Trans::No ? N : K;
  if (!B) throw std::invalid_argument("PrepackedB::pack: B is null");
  if (ldb < stored_cols)
    throw std::invalid_argument("PrepackedB::pack: ldb=" + std::to_string(ldb) + " is less than the " +
                                std::to_string(stored_cols) + " columns of the stored B");
  PrepackedB p;
  p.kernel_ = &kernel;
  p.k_ = K;
  p.n_ = N;
  p.n_padded_ = (N + kernel.nr - 1) / kernel.nr * kernel.nr;
  p.panels_ = Tensor({K * p.n_padded_});
  // The driver's k-blocks (gemm_internal.h PackedBView): block [k0, k0 + kc) at k0·n_padded.
  const int64_t KC = gemm_detail::k_block_length(K, kernel.kc);
  for (int64_t k0 = 0; k0 < K; k0 += KC) {
    const int64_t kc = std::min(KC, K - k0);
    kernel.pack_b(tb, B, ldb, k0, 0, kc, N, p.panels_.data() + k0 * p.n_padded_);
  }
  return p;
}

PrepackedB PrepackedB::linear_weight(const float* W, int64_t out, int64_t in) {
  return pack(active_isa(), Trans::Yes, W, in, in, out);
}

const char* PrepackedB::kernel_name_for(Isa isa, int64_t N) { return kernel_for_width(isa, N).name; }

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
  gemm_detail::gemm_packed_b(*B.kernel(), M, B.n(), K, 1.f, A, lda, gemm_detail::PackedBView{B.panels(), B.n_padded()},
                             beta, C, ldc, epilogue);
}

}  // namespace stacom
