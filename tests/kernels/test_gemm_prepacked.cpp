// tests/kernels/test_gemm_prepacked.cpp — the GEMM on a prepacked B with its fused epilogue
// (kernels/gemm/gemm_prepacked.h): against gemm_ref<double> plus the bias at odd sizes (one and
// several k-blocks, partial panels, padded leading dimensions), bitwise against the unfused path
// (gemm_packed, then the bias loop, then the activation), 1 vs 2 threads bit for bit, and its errors.
//
// Tolerance of the reference comparison, per element: the float32 worst case for a sum of K
// products plus β·c0 and the bias (Higham, "Accuracy and Stability of Numerical Algorithms", §3.1),
// |ĉ − c| ≤ γ_n·(Σ_k|a_ik·b_kj| + |β·c0| + |bias_j|), γ_n = n·u/(1 − n·u), u = 2⁻²⁴, n = K + 3.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "kernels/cpu.h"
#include "kernels/gemm.h"
#include "kernels/gemm/gemm_internal.h"
#include "kernels/gemm/gemm_prepacked.h"
#include "kernels/ops/activation.h"
#include "tests/kernels/test_gemm_support.h"

using namespace stacom;

namespace {

using stacom::test::GemmCase;
using stacom::test::GemmData;

// Sizes: one k-block and several (K above 1.25·kc for every kernel: kc ≤ 512), panels cut at odd
// column counts, rows below and above one micro-tile, tiny and network-like shapes.
const GemmCase kCases[] = {
    {1, 1, 1, Trans::Yes, 0},        {3, 17, 5, Trans::No, 2},      {17, 49, 33, Trans::Yes, 3},
    {37, 100, 700, Trans::Yes, 1},   {64, 235, 512, Trans::Yes, 0}, {129, 97, 1100, Trans::No, 5},
    {256, 1024, 512, Trans::Yes, 0}, {9, 4100, 40, Trans::Yes, 0},
};

TEST_CASE("gemm_prepacked: every ISA vs gemm_ref<double> + bias, beta 0 and 1") {
  uint64_t seed = 500;
  for (const GemmCase& cs : kCases)
    for (float beta : {0.f, 1.f}) {
      const GemmData d(cs, seed++);
      // Reference in double, and the per-element bound of the file comment.
      std::vector<double> A(d.A.begin(), d.A.end()), B(d.B.begin(), d.B.end()), C(d.C0.begin(), d.C0.end());
      gemm_ref<double>(Trans::No, cs.tb, cs.M, cs.N, cs.K, 1.0, A.data(), d.lda, B.data(), d.ldb, double(beta),
                       C.data(), d.ldc);
      for (double& x : A) x = std::fabs(x);
      for (double& x : B) x = std::fabs(x);
      std::vector<double> S(C.size(), 0.0);
      gemm_ref<double>(Trans::No, cs.tb, cs.M, cs.N, cs.K, 1.0, A.data(), d.lda, B.data(), d.ldb, 0.0, S.data(), d.ldc);
      const double u = std::ldexp(1.0, -24), n = double(cs.K + 3), gamma = n * u / (1 - n * u);
      for (Isa isa : test::supported_gemm_isas()) {
        const PrepackedB pb = PrepackedB::pack(isa, cs.tb, d.B.data(), d.ldb, cs.K, cs.N);
        CHECK(pb.k() == cs.K);
        CHECK(pb.n() == cs.N);
        std::vector<float> out = d.C0;
        gemm_f32_prepacked(cs.M, cs.K, d.A.data(), d.lda, pb, beta, out.data(), d.ldc, d.bias.data());
        double worst = 0;
        bool padding_intact = true;
        for (int64_t i = 0; i < cs.M; ++i)
          for (int64_t j = 0; j < d.ldc; ++j) {
            const size_t e = size_t(i * d.ldc + j);
            if (j >= cs.N) {
              padding_intact &= std::memcmp(&out[e], &d.C0[e], sizeof(float)) == 0;
              continue;
            }
            const double ref = C[e] + double(d.bias[size_t(j)]);
            const double bound =
                gamma * (S[e] + std::fabs(double(beta) * d.C0[e]) + std::fabs(double(d.bias[size_t(j)]))) +
                std::numeric_limits<float>::denorm_min();
            const double diff = std::fabs(double(out[e]) - ref);
            worst = std::max(worst, std::isnan(diff) ? INFINITY : diff / bound);
          }
        INFO(isa_name(isa) << " " << pb.kernel_name() << " " << d.str() << " beta=" << beta
                           << " worst diff/bound=" << worst);
        CHECK(worst <= 1.0);
        CHECK(padding_intact);
      }
    }
}

TEST_CASE("gemm_prepacked: bitwise the unfused path (gemm_packed, bias loop, activation), every ISA") {
  uint64_t seed = 700;
  for (const GemmCase& cs : kCases)
    for (GemmActivation act : {GemmActivation::None, GemmActivation::GeluErf}) {
      const GemmData d(cs, seed++);
      const float beta = act == GemmActivation::None ? 1.f : 0.f;
      for (Isa isa : test::supported_gemm_isas()) {
        const PrepackedB pb = PrepackedB::pack(isa, cs.tb, d.B.data(), d.ldb, cs.K, cs.N);
        std::vector<float> fused = d.C0, plain = d.C0;
        gemm_f32_prepacked(cs.M, cs.K, d.A.data(), d.lda, pb, beta, fused.data(), d.ldc, d.bias.data(), act);
        gemm_detail::gemm_packed(*pb.kernel(), Trans::No, cs.tb, cs.M, cs.N, cs.K, 1.f, d.A.data(), d.lda, d.B.data(),
                                 d.ldb, beta, plain.data(), d.ldc);
        for (int64_t i = 0; i < cs.M; ++i) {
          float* row = plain.data() + i * d.ldc;
          for (int64_t j = 0; j < cs.N; ++j) row[j] += d.bias[size_t(j)];
          if (act == GemmActivation::GeluErf) activation_forward_f32(isa, Activation::GeluErf, row, cs.N, row);
        }
        INFO(isa_name(isa) << " " << d.str() << (act == GemmActivation::GeluErf ? " gelu" : " residual"));
        CHECK(std::memcmp(fused.data(), plain.data(), fused.size() * sizeof(float)) == 0);
      }
    }
}

TEST_CASE("gemm_prepacked: 1 vs 2 threads give the same bits, every ISA") {
  const int saved = omp_get_max_threads();
  uint64_t seed = 900;
  for (const GemmCase& cs : kCases)
    for (GemmActivation act : {GemmActivation::None, GemmActivation::GeluErf}) {
      const GemmData d(cs, seed++);
      for (Isa isa : test::supported_gemm_isas()) {
        const PrepackedB pb = PrepackedB::pack(isa, cs.tb, d.B.data(), d.ldb, cs.K, cs.N);
        std::vector<float> one = d.C0, two = d.C0;
        omp_set_num_threads(1);
        gemm_f32_prepacked(cs.M, cs.K, d.A.data(), d.lda, pb, 1.f, one.data(), d.ldc, d.bias.data(), act);
        omp_set_num_threads(2);
        gemm_f32_prepacked(cs.M, cs.K, d.A.data(), d.lda, pb, 1.f, two.data(), d.ldc, d.bias.data(), act);
        INFO(isa_name(isa) << " " << d.str());
        CHECK(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)) == 0);
      }
    }
  omp_set_num_threads(saved);
}

TEST_CASE("gemm_prepacked: linear_weight packs Wᵀ for the active ISA, without bias = gemm_f32 (packed path)") {
  // Widths the default 48-column panels fit exactly (1536) and do not (512, 235): whichever tile the
  // packing picks, the bits are those of gemm_f32 with the default kernel.
  const gemm_detail::GemmKernel& base = gemm_detail::gemm_kernel_for(active_isa());
  for (int64_t N : {512, 1536, 235}) {
    const GemmData d({256, N, 512, Trans::Yes, 0}, 1234 + uint64_t(N));
    const PrepackedB pb = PrepackedB::linear_weight(d.B.data(), N, 512);
    INFO("N=" << N << " packed for " << pb.kernel_name());
    CHECK(pb.kernel()->mr == base.mr);
    CHECK(pb.kernel()->kc == base.kc);
    CHECK(pb.n_padded() <= (N + base.nr - 1) / base.nr * base.nr);
    if (N % base.nr == 0) CHECK(pb.kernel() == &base);
    std::vector<float> fused(d.C0.size()), plain(d.C0.size());
    gemm_f32_prepacked(256, 512, d.A.data(), d.lda, pb, 0.f, fused.data(), d.ldc);
    gemm_f32(Trans::No, Trans::Yes, 256, N, 512, 1.f, d.A.data(), d.lda, d.B.data(), d.ldb, 0.f, plain.data(), d.ldc);
    CHECK(std::memcmp(fused.data(), plain.data(), fused.size() * sizeof(float)) == 0);
  }
}

TEST_CASE("gemm_prepacked: bad arguments are clear errors") {
  const GemmData d({8, 16, 32, Trans::Yes, 0}, 77);
  const PrepackedB pb = PrepackedB::linear_weight(d.B.data(), 16, 32);
  std::vector<float> C(8 * 16);
  CHECK_THROWS_WITH_AS(gemm_f32_prepacked(8, 31, d.A.data(), 32, pb, 0.f, C.data(), 16),
                       doctest::Contains("B was packed with K=32"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(gemm_f32_prepacked(8, 32, d.A.data(), 32, PrepackedB(), 0.f, C.data(), 16),
                       doctest::Contains("never packed"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(gemm_f32_prepacked(8, 32, d.A.data(), 32, pb, 0.f, C.data(), 15), doctest::Contains("ldc=15"),
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(PrepackedB::pack(Isa::Generic, Trans::No, d.B.data(), 3, 32, 16), doctest::Contains("ldb=3"),
                       std::invalid_argument);
  CHECK_THROWS_AS(PrepackedB::pack(Isa::Generic, Trans::No, d.B.data(), 16, 0, 16), std::invalid_argument);
}

}  // namespace
