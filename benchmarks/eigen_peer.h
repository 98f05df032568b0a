// benchmarks/eigen_peer.h — the Eigen peers' work (gemm_*, attention, layer_norm), built in eigen_peer_avx512.cpp
// with the AVX-512 flags (cmake/StacomIsa.cmake), the instruction set a user's -march=native gives Eigen on this
// CPU: Eigen picks its packets and kernels at compile time, and at baseline x86-64 it gets SSE2 only. The cases
// call these functions only after require_eigen_peer().
#pragma once

#include <cstdint>
#include <string>

#include "benchmarks/harness.h"
#include "kernels/cpu.h"

namespace stacom::bench {

// "3.4.0", and Eigen::SimdInstructionSetsInUse() of the peer's build ("AVX512, FMA, AVX2, ...").
const char* eigen_peer_version();
const char* eigen_peer_simd();

// For a peer's setup: throws PeerSkipped on a CPU without AVX-512.
inline void require_eigen_peer() {
  if (!isa_supported(Isa::Avx512)) throw PeerSkipped("the Eigen peer is built for AVX-512, which this CPU lacks");
}

// The peer_kernel column: "eigen 3.4.0 AVX512, FMA, AVX2, AVX, SSE, SSE2, SSE3, SSSE3, SSE4.1, SSE4.2".
inline std::string eigen_peer_kernel() {
  return std::string("eigen ") + eigen_peer_version() + " " + eigen_peer_simd();
}

// Eigen::setNbThreads.
void eigen_peer_set_threads(int threads);

// C (M, N) = A (M, K) · B, all row-major and contiguous; B is (N, K) and used transposed (a linear layer's W)
// when b_transposed, else (K, N).
void eigen_peer_gemm(bool b_transposed, int64_t M, int64_t N, int64_t K, const float* a, const float* b, float* c);

// The attention core with one zero key: per head h, ctx_h = softmax([q_h·k_hᵀ·scale, 0])·[v_h; 0]. q, k, v and
// ctx are (tokens, heads·head_dim) row-major; head h is columns h·head_dim ... (h + 1)·head_dim − 1.
void eigen_peer_attention(int64_t tokens, int64_t heads, int64_t head_dim, float scale, const float* q, const float* k,
                          const float* v, float* ctx);

// Non-affine layer norm of the rows of x (rows, width) into y.
void eigen_peer_layer_norm(int64_t rows, int64_t width, float eps, const float* x, float* y);

}  // namespace stacom::bench
