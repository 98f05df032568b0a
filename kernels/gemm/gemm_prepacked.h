// kernels/gemm/gemm_prepacked.h — GEMM with the B operand packed once ahead of time, and a fused
// epilogue (bias, activation) on every finished C tile.
//
// A network's weights do not change between calls, yet gemm_f32 packs op(B) into the micro-kernel's
// panel layout on every call (a transposing copy of the whole weight, for a linear layer's
// y = x·Wᵀ). PrepackedB does that copy once, at load; gemm_f32_prepacked then reads the panels
// directly. The epilogue adds the bias and applies GELU to each tile while the tile is still in L1
// (Classic: after its last k-block; Strassen: the bias with a C block's first product, GELU after its
// last), instead of two more passes over C.
//
// Results (GemmAlgorithm::Classic): bitwise the same as the packed path of gemm_f32_isa (same ISA;
// gemm_f32 takes an unpacked path for tiny products instead) followed by the bias loop and the
// activation. Either algorithm: bitwise independent of the thread count (the tiles and k-blocks
// depend on the shape alone; gemm_internal.h). The naive reference is gemm_ref (kernels/gemm.h) plus
// the bias and kernels/ops/reference/activation_ref.h.
#pragma once

#include <cstdint>

#include "kernels/cpu.h"
#include "kernels/gemm.h"
#include "kernels/tensor.h"

namespace stacom {

namespace gemm_detail {
struct GemmKernel;
}

// What the epilogue applies after the bias (kernels/ops/activation.h semantics).
enum class GemmActivation : uint8_t { None, GeluErf };

// How gemm_f32_prepacked multiplies by a PrepackedB, fixed when B is packed:
//   Classic   the blocked product (8 half-size products' worth of multiply-adds), bitwise the same as
//             gemm_f32_isa's packed path;
//   Strassen  one level of Strassen's algorithm (kernels/gemm/gemm_strassen.cpp): 7 half-size products,
//             12.5 % fewer multiply-adds, B stored as 7 quarter-size operands (1.75× the floats of
//             Classic); not bitwise Classic (another summation), error within a small multiple of it.
enum class GemmAlgorithm : uint8_t { Classic, Strassen };

// op(B) (K × N) in the panel layout of one micro-kernel of an ISA (see pack). Immutable
// once packed; copies share the panels.
class PrepackedB {
 public:
  PrepackedB() = default;
  // op(B) = B (K × N, row stride ldb) or Bᵀ (B stored (N, K)); packed for a micro-kernel of isa: the
  // default one, or a variant with the same rows and k-blocks whose panels fit N better (same bits;
  // gemm_prepacked.cpp). Throws std::invalid_argument when the CPU lacks isa, or on bad sizes.
  // Strassen needs K and N even (std::invalid_argument otherwise).
  static PrepackedB pack(Isa isa, Trans tb, const float* B, int64_t ldb, int64_t K, int64_t N,
                         GemmAlgorithm algorithm = GemmAlgorithm::Classic);
  // A linear layer's weight W (out, in) as PyTorch stores it: op(B) = Wᵀ, K = in, N = out. Packed for
  // active_isa().
  static PrepackedB linear_weight(const float* W, int64_t out, int64_t in,
                                  GemmAlgorithm algorithm = GemmAlgorithm::Classic);

  // The faster algorithm for a K × N weight by the measurements in gemm_strassen.cpp (one thread,
  // AVX-512, 128-row products): Strassen when K and N are even and at least 512, else Classic. Chosen
  // at packing, before the row count is known: products of fewer than 2·MR rows then take Strassen's
  // plain form (the same multiply-adds as Classic, the sums' packing on top). The environment
  // variable STACOM_STRASSEN=0 makes it Classic always (bitwise gemm_f32_isa's packed path, 1/1.75
  // of Strassen's weight memory).
  static GemmAlgorithm fastest_algorithm(int64_t K, int64_t N);

  // The micro-kernel pack(isa, ·, N) would pick for a weight N columns wide (for reports).
  static const char* kernel_name_for(Isa isa, int64_t N, GemmAlgorithm algorithm = GemmAlgorithm::Classic);

  bool empty() const { return kernel_ == nullptr; }
  int64_t k() const { return k_; }
  int64_t n() const { return n_; }
  const char* kernel_name() const;
  GemmAlgorithm algorithm() const { return algorithm_; }
  const gemm_detail::GemmKernel* kernel() const { return kernel_; }
  // Classic: see gemm_internal.h PackedBView; Strassen: StrassenBView, the operands' width padded.
  const float* panels() const { return panels_.data(); }
  int64_t n_padded() const { return n_padded_; }
  int64_t floats() const { return panels_.numel(); }  // the packed floats held

 private:
  const gemm_detail::GemmKernel* kernel_ = nullptr;
  GemmAlgorithm algorithm_ = GemmAlgorithm::Classic;
  int64_t k_ = 0, n_ = 0, n_padded_ = 0;
  // Classic: (K·n_padded) floats, k-block after k-block; Strassen: 7 operands of (K/2 · n_padded).
  Tensor panels_;
};

// C (M, N) = act(A·op(B) + beta·C + bias), A (M, K) row-major with row stride lda, B.k() == K, by
// B.algorithm().
// bias: (N) or nullptr. beta = 0 never reads C. With beta = 1 and C holding a residual stream, this
// is the residual update of a transformer block in one pass.
void gemm_f32_prepacked(int64_t M, int64_t K, const float* A, int64_t lda, const PrepackedB& B, float beta, float* C,
                        int64_t ldc, const float* bias = nullptr, GemmActivation act = GemmActivation::None);

}  // namespace stacom
