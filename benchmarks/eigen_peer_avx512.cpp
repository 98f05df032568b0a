// benchmarks/eigen_peer_avx512.cpp — the Eigen peers' work, compiled with the AVX-512 flags (cmake/StacomIsa.cmake):
// EIGEN_VECTORIZE_AVX512 and FMA, 16-float packets, the Eigen code paths -march=native selects on an AVX-512 CPU
// (with generic tuning; benchmarks/README.md). Called only when the CPU has AVX-512 (benchmarks/eigen_peer.h).
//
// Eigen's inline functions depend on the SIMD flags (e.g. aligned_malloc/aligned_free: 64-byte handmade
// alignment here, plain malloc at baseline) and the linker keeps one copy of each across the binary, which
// also holds the engine's baseline Eigen code. Renaming the namespace gives this file's Eigen symbols of its own.
#define Eigen StacomEigenAvx512
// GCC 12 warns about _mm512_undefined_ps() (a self-initialised variable) wherever Eigen's AVX-512 packets inline it.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/Core>

#include "benchmarks/eigen_peer.h"

#define STACOM_EIGEN_STR_(x) #x
#define STACOM_EIGEN_STR(x) STACOM_EIGEN_STR_(x)

namespace stacom::bench {

namespace {
using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
}  // namespace

const char* eigen_peer_version() {
  return STACOM_EIGEN_STR(EIGEN_WORLD_VERSION) "." STACOM_EIGEN_STR(EIGEN_MAJOR_VERSION) "." STACOM_EIGEN_STR(
      EIGEN_MINOR_VERSION);
}

const char* eigen_peer_simd() { return Eigen::SimdInstructionSetsInUse(); }

void eigen_peer_set_threads(int threads) { Eigen::setNbThreads(threads); }

void eigen_peer_gemm(bool b_transposed, int64_t M, int64_t N, int64_t K, const float* a, const float* b, float* c) {
  Eigen::Map<const RowMajor> x(a, M, K);
  Eigen::Map<RowMajor> y(c, M, N);
  if (b_transposed) {
    Eigen::Map<const RowMajor> w(b, N, K);
    y.noalias() = x * w.transpose();
  } else {
    Eigen::Map<const RowMajor> bm(b, K, N);
    y.noalias() = x * bm;
  }
}

void eigen_peer_attention(int64_t tokens, int64_t heads, int64_t head_dim, float scale, const float* q_all,
                          const float* k_all, const float* v_all, float* ctx) {
  using Strided = Eigen::Map<const RowMajor, 0, Eigen::OuterStride<>>;
  const int64_t ld = heads * head_dim;
  for (int64_t h = 0; h < heads; ++h) {
    Strided q(q_all + h * head_dim, tokens, head_dim, Eigen::OuterStride<>(ld));
    Strided k(k_all + h * head_dim, tokens, head_dim, Eigen::OuterStride<>(ld));
    Strided v(v_all + h * head_dim, tokens, head_dim, Eigen::OuterStride<>(ld));
    RowMajor logits = (q * k.transpose()) * scale;  // (L, S); the zero key adds logit 0
    Eigen::VectorXf m = logits.rowwise().maxCoeff().cwiseMax(0.f);
    RowMajor e = (logits.colwise() - m).array().exp().matrix();
    Eigen::VectorXf denom = e.rowwise().sum() + (-m).array().exp().matrix();  // + e^(0 − m)
    e = e.array().colwise() / denom.array();
    Eigen::Map<RowMajor, 0, Eigen::OuterStride<>> out(ctx + h * head_dim, tokens, head_dim, Eigen::OuterStride<>(ld));
    out.noalias() = e * v;
  }
}

void eigen_peer_layer_norm(int64_t rows, int64_t width, float eps, const float* x_data, float* y_data) {
  Eigen::Map<const RowMajor> x(x_data, rows, width);
  Eigen::Map<RowMajor> y(y_data, rows, width);
  const Eigen::VectorXf mean = x.rowwise().mean();
  y = x.colwise() - mean;
  const Eigen::VectorXf rstd = ((y.rowwise().squaredNorm() / float(width)).array() + eps).rsqrt().matrix();
  y = y.array().colwise() * rstd.array();
}

}  // namespace stacom::bench
