// tests/kernels/test_gemm_strassen.cpp — one-level Strassen over a prepacked B (GemmAlgorithm::Strassen,
// kernels/gemm/gemm_strassen.cpp) and the two micro-kernel entry points it adds (micro_dual,
// pack_a_sum): against gemm_ref<double> with a rigorous per-element bound, its error against the
// classic path's, 1 vs 2 threads bit for bit, the helpers bitwise against micro / pack_a, and errors.
//
// Bound (per element, from the algorithm's structure, not from its output): every product that
// reaches C[i][j] multiplies an A operand whose entries are at most A*[i][k] (the sum of |A| over the
// four entries of the 2 × 2 block structure that A's sums can combine: rows i and i ± M/2, columns k
// and k ± K/2; for a left-over row its two columns) by a B operand whose entries are at most B*[k][j]
// (likewise over B's four blocks). Each product is a k-sum of kh = K/2 terms of once-rounded sums,
// and at most four products, the bias and β·c0 are summed into C[i][j], so (Higham, "Accuracy and
// Stability of Numerical Algorithms", §3.1)
//   |ĉ − c| ≤ γ_{kh+8}·(4·Σ_k A*[i][k]·B*[k][j] + |β·c0| + |bias_j|),  γ_n = n·u/(1 − n·u), u = 2⁻²⁴.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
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

// Rows below one register tile per half (all rows plain), odd M (a left-over row), several k-blocks per
// half (K/2 above 1.25·kc = 640), partial panels, network shapes.
const GemmCase kCases[] = {
    {1, 2, 2, Trans::Yes, 0},        {5, 34, 18, Trans::No, 1},       {16, 64, 64, Trans::Yes, 0},
    {17, 98, 130, Trans::Yes, 3},    {33, 100, 1400, Trans::No, 2},   {128, 512, 512, Trans::Yes, 0},
    {129, 1536, 512, Trans::Yes, 0}, {128, 512, 1024, Trans::Yes, 1}, {64, 2050, 40, Trans::Yes, 0},
};

// The reference in double, and the bound of the file comment (the row halving as gemm_strassen_b does
// it: halves of M/2 rows when M/2 ≥ MR, the rest plain).
struct Reference {
  std::vector<double> C, bound;
};

Reference reference(const GemmData& d, float beta, int mr) {
  const GemmCase& cs = d.c;
  const int64_t kh = cs.K / 2, nh = cs.N / 2;
  const int64_t mh = cs.M / 2 >= mr ? cs.M / 2 : 0;
  Reference r;
  r.C.assign(size_t(cs.M * d.ldc), 0.0);
  r.bound.assign(r.C.size(), 0.0);
  std::vector<double> A(d.A.begin(), d.A.end()), B(d.B.begin(), d.B.end());
  for (int64_t i = 0; i < cs.M; ++i)
    for (int64_t j = 0; j < cs.N; ++j) r.C[size_t(i * d.ldc + j)] = double(beta) * d.C0[size_t(i * d.ldc + j)];
  gemm_ref<double>(Trans::No, cs.tb, cs.M, cs.N, cs.K, 1.0, A.data(), d.lda, B.data(), d.ldb, 1.0, r.C.data(), d.ldc);
  // B*[k][j] for k < kh, j < nh: Σ over the four blocks of |op(B)|.
  std::vector<double> Bs(size_t(kh * nh));
  for (int64_t k = 0; k < kh; ++k)
    for (int64_t j = 0; j < nh; ++j)
      Bs[size_t(k * nh + j)] =
          std::fabs(d.b(k, j)) + std::fabs(d.b(k, j + nh)) + std::fabs(d.b(k + kh, j)) + std::fabs(d.b(k + kh, j + nh));
  const double u = std::ldexp(1.0, -24), n = double(kh + 8), gamma = n * u / (1 - n * u);
  std::vector<double> As(static_cast<size_t>(kh));
  for (int64_t i = 0; i < cs.M; ++i) {
    const bool halved = i < 2 * mh;
    const int64_t i0 = halved ? i % mh : i;
    for (int64_t k = 0; k < kh; ++k) {
      double s = std::fabs(d.A[size_t(i0 * d.lda + k)]) + std::fabs(d.A[size_t(i0 * d.lda + k + kh)]);
      if (halved)
        s += std::fabs(d.A[size_t((i0 + mh) * d.lda + k)]) + std::fabs(d.A[size_t((i0 + mh) * d.lda + k + kh)]);
      As[size_t(k)] = s;
    }
    for (int64_t j = 0; j < cs.N; ++j) {
      double s = 0;
      for (int64_t k = 0; k < kh; ++k) s += As[size_t(k)] * Bs[size_t(k * nh + j % nh)];
      const size_t e = size_t(i * d.ldc + j);
      r.bound[e] = gamma * (4 * s + std::fabs(double(beta) * d.C0[e]) + std::fabs(double(d.bias[size_t(j)]))) +
                   std::numeric_limits<float>::denorm_min();
    }
  }
  return r;
}

TEST_CASE("gemm_strassen: every ISA vs gemm_ref<double> + bias within the Strassen bound, beta 0 and 1") {
  uint64_t seed = 3100;
  for (const GemmCase& cs : kCases)
    for (float beta : {0.f, 1.f}) {
      const GemmData d(cs, seed++);
      for (Isa isa : test::supported_gemm_isas()) {
        const PrepackedB pb = PrepackedB::pack(isa, cs.tb, d.B.data(), d.ldb, cs.K, cs.N, GemmAlgorithm::Strassen);
        REQUIRE(pb.algorithm() == GemmAlgorithm::Strassen);
        CHECK(pb.floats() == 7 * (cs.K / 2) * pb.n_padded());
        const Reference ref = reference(d, beta, pb.kernel()->mr);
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
            const double diff = std::fabs(double(out[e]) - (ref.C[e] + double(d.bias[size_t(j)])));
            worst = std::max(worst, std::isnan(diff) ? INFINITY : diff / ref.bound[e]);
          }
        INFO(isa_name(isa) << " " << pb.kernel_name() << " " << d.str() << " beta=" << beta
                           << " worst diff/bound=" << worst);
        CHECK(worst <= 1.0);
        CHECK(padding_intact);
      }
    }
}

// f(d, isa, pb) for every case (operands from seeds seed0, seed0 + 1, ...) on every ISA, B packed for
// Strassen.
template <class F>
void for_each_strassen_product(uint64_t seed0, F&& f) {
  uint64_t seed = seed0;
  for (const GemmCase& cs : kCases) {
    const GemmData d(cs, seed++);
    for (Isa isa : test::supported_gemm_isas())
      f(d, isa, PrepackedB::pack(isa, cs.tb, d.B.data(), d.ldb, cs.K, cs.N, GemmAlgorithm::Strassen));
  }
}

TEST_CASE("gemm_strassen: the fused GELU = the product, then the activation, bit for bit") {
  for_each_strassen_product(3300, [](const GemmData& d, Isa isa, const PrepackedB& pb) {
    const GemmCase& cs = d.c;
    std::vector<float> fused = d.C0, plain = d.C0;
    gemm_f32_prepacked(cs.M, cs.K, d.A.data(), d.lda, pb, 0.f, fused.data(), d.ldc, d.bias.data(),
                       GemmActivation::GeluErf);
    gemm_f32_prepacked(cs.M, cs.K, d.A.data(), d.lda, pb, 0.f, plain.data(), d.ldc, d.bias.data());
    for (int64_t i = 0; i < cs.M; ++i) {
      float* row = plain.data() + i * d.ldc;
      activation_forward_f32(isa, Activation::GeluErf, row, cs.N, row);
    }
    INFO(isa_name(isa) << " " << d.str());
    CHECK(std::memcmp(fused.data(), plain.data(), fused.size() * sizeof(float)) == 0);
  });
}

TEST_CASE("gemm_strassen: its error is of the classic path's size on the network's shapes") {
  // Max |error| against double over the whole product. Strassen's sums of blocks enter its products,
  // so its error is larger than the classic path's; measured when this test was written: 1.4x and 2.0x
  // (AVX-512), 2.1x and 2.2x (AVX2), 2.2x and 2.0x (generic) on the two shapes. A wrong sign or
  // operand would be off by the size of the entries (~10), not a small factor of 1e-5.
  for (const GemmCase& cs : {GemmCase{128, 1536, 512, Trans::Yes, 0}, GemmCase{128, 512, 1024, Trans::Yes, 0}}) {
    const GemmData d(cs, 4242);
    std::vector<double> A(d.A.begin(), d.A.end()), B(d.B.begin(), d.B.end()), C(size_t(cs.M * d.ldc));
    gemm_ref<double>(Trans::No, cs.tb, cs.M, cs.N, cs.K, 1.0, A.data(), d.lda, B.data(), d.ldb, 0.0, C.data(), d.ldc);
    const auto max_error = [&](GemmAlgorithm alg) {
      const PrepackedB pb = PrepackedB::pack(active_isa(), cs.tb, d.B.data(), d.ldb, cs.K, cs.N, alg);
      std::vector<float> out(C.size());
      gemm_f32_prepacked(cs.M, cs.K, d.A.data(), d.lda, pb, 0.f, out.data(), d.ldc);
      double e = 0;
      for (size_t i = 0; i < C.size(); ++i) e = std::max(e, std::fabs(double(out[i]) - C[i]));
      return e;
    };
    const double classic = max_error(GemmAlgorithm::Classic), strassen = max_error(GemmAlgorithm::Strassen);
    INFO(d.str() << " max error classic " << classic << " strassen " << strassen);
    CHECK(strassen <= 3.0 * classic);
    CHECK(strassen != classic);  // another summation, not the classic path in disguise
  }
}

TEST_CASE("gemm_strassen: 1 vs 2 threads give the same bits, every ISA") {
  const int saved = omp_get_max_threads();
  for_each_strassen_product(3500, [](const GemmData& d, Isa isa, const PrepackedB& pb) {
    const GemmCase& cs = d.c;
    std::vector<float> one = d.C0, two = d.C0;
    omp_set_num_threads(1);
    gemm_f32_prepacked(cs.M, cs.K, d.A.data(), d.lda, pb, 1.f, one.data(), d.ldc, d.bias.data(),
                       GemmActivation::GeluErf);
    omp_set_num_threads(2);
    gemm_f32_prepacked(cs.M, cs.K, d.A.data(), d.lda, pb, 1.f, two.data(), d.ldc, d.bias.data(),
                       GemmActivation::GeluErf);
    INFO(isa_name(isa) << " " << d.str());
    CHECK(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)) == 0);
  });
  omp_set_num_threads(saved);
}

TEST_CASE(
    "gemm_strassen: micro_dual writes micro's bits to C and the same product to C2; pack_a_sum = pack_a of the sum") {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (Isa isa : test::supported_gemm_isas())
    for (const gemm_detail::GemmKernel& kern : gemm_detail::gemm_kernel_variants_for(isa)) {
      const int MR = kern.mr, NR = kern.nr;
      for (int64_t kc : {1, 7, 64, 200}) {  // 200: pack_a_sum's second 128-step chunk
        // pack_a_sum over a block of 2·MR + 3 rows (a partial last panel), against pack_a of the float sum.
        const int64_t mc = 2 * MR + 3, lda = kc + 5;
        std::vector<float> A1(size_t(mc * lda)), A2(A1.size()), S(A1.size());
        for (size_t i = 0; i < A1.size(); ++i) {
          A1[i] = u(rng);
          A2[i] = u(rng);
          S[i] = A1[i] - A2[i];
        }
        const size_t ap_floats = size_t((mc + MR - 1) / MR * MR * kc);
        std::vector<float> ap_sum(ap_floats, NAN), ap_ref(ap_floats, NAN), ap_one(ap_floats, NAN);
        kern.pack_a_sum(A1.data(), A2.data(), -1.f, lda, mc, kc, ap_sum.data());
        kern.pack_a(Trans::No, S.data(), lda, 0, 0, mc, kc, ap_ref.data());
        INFO(kern.name << " kc=" << kc);
        CHECK(std::memcmp(ap_sum.data(), ap_ref.data(), ap_floats * sizeof(float)) == 0);
        kern.pack_a_sum(A1.data(), nullptr, 0.f, lda, mc, kc, ap_one.data());
        kern.pack_a(Trans::No, A1.data(), lda, 0, 0, mc, kc, ap_ref.data());
        CHECK(std::memcmp(ap_one.data(), ap_ref.data(), ap_floats * sizeof(float)) == 0);

        // micro_dual on one tile, full and partial, beta 0 / 1, with and without biases.
        std::vector<float> bp(size_t(kc * NR) + 16);
        float* bpa = reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(bp.data()) + 63) & ~uintptr_t(63));
        for (int64_t i = 0; i < kc * NR; ++i) bpa[i] = u(rng);
        std::vector<float> bias1(static_cast<size_t>(NR)), bias2(static_cast<size_t>(NR));
        for (float& x : bias1) x = u(rng);
        for (float& x : bias2) x = u(rng);
        const int64_t ldc = NR + 3;
        for (int m : {MR, MR - 1})
          for (int n : {NR, NR - 5})
            for (float beta : {0.f, 1.f}) {
              std::vector<float> C0(size_t(MR * ldc)), C20(C0.size());
              for (float& x : C0) x = u(rng);
              for (float& x : C20) x = u(rng);
              std::vector<float> c = C0, c2 = C20, c_ref = C0, c2_ref = C20;
              const float beta2 = 1.f - beta;  // the two destinations' betas differ, both values covered
              kern.micro_dual(kc, ap_ref.data(), bpa, nullptr, m, n, ldc, c.data(), 1.f, beta, bias1.data(), c2.data(),
                              -1.f, beta2, beta == 0.f ? nullptr : bias2.data());
              kern.micro(kc, ap_ref.data(), bpa, c_ref.data(), ldc, m, n, 1.f, beta, bias1.data(), nullptr);
              kern.micro(kc, ap_ref.data(), bpa, c2_ref.data(), ldc, m, n, -1.f, beta2,
                         beta == 0.f ? nullptr : bias2.data(), nullptr);
              INFO("m=" << m << " n=" << n << " beta=" << beta << " beta2=" << beta2);
              CHECK(std::memcmp(c.data(), c_ref.data(), c.size() * sizeof(float)) == 0);
              CHECK(std::memcmp(c2.data(), c2_ref.data(), c2.size() * sizeof(float)) == 0);
              // C2 null: C alone, as micro.
              std::vector<float> c_only = C0;
              kern.micro_dual(kc, ap_ref.data(), bpa, nullptr, m, n, ldc, c_only.data(), 1.f, beta, bias1.data(),
                              nullptr, 0.f, 0.f, nullptr);
              CHECK(std::memcmp(c_only.data(), c_ref.data(), c.size() * sizeof(float)) == 0);
            }
      }
    }
}

TEST_CASE("gemm_strassen: choice, sizes and errors") {
  const char* env = std::getenv("STACOM_STRASSEN");
  const GemmAlgorithm large = env && std::string(env) == "0" ? GemmAlgorithm::Classic : GemmAlgorithm::Strassen;
  CHECK(PrepackedB::fastest_algorithm(512, 512) == large);
  CHECK(PrepackedB::fastest_algorithm(1024, 1536) == large);
  CHECK(PrepackedB::fastest_algorithm(238, 512) == GemmAlgorithm::Classic);  // too shallow
  CHECK(PrepackedB::fastest_algorithm(512, 235) == GemmAlgorithm::Classic);  // odd width
  CHECK(PrepackedB::fastest_algorithm(64, 64) == GemmAlgorithm::Classic);
  const GemmData d({8, 16, 32, Trans::Yes, 0}, 78);
  CHECK_THROWS_WITH_AS(PrepackedB::pack(Isa::Generic, Trans::Yes, d.B.data(), 32, 31, 16, GemmAlgorithm::Strassen),
                       doctest::Contains("even"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(PrepackedB::pack(Isa::Generic, Trans::Yes, d.B.data(), 32, 32, 15, GemmAlgorithm::Strassen),
                       doctest::Contains("even"), std::invalid_argument);
  // The operands are 32-wide panels where they tie with the default's 48 (768 = 16·48 = 24·32).
  if (isa_supported(Isa::Avx512)) {
    CHECK(std::string(PrepackedB::kernel_name_for(Isa::Avx512, 1536, GemmAlgorithm::Strassen)) ==
          "gemm_f32_avx512_8x32");
    CHECK(std::string(PrepackedB::kernel_name_for(Isa::Avx512, 1536)) == "gemm_f32_avx512_8x48");
  }
  // K mismatch is still caught for a Strassen B.
  const PrepackedB pb = PrepackedB::pack(active_isa(), Trans::Yes, d.B.data(), 32, 32, 16, GemmAlgorithm::Strassen);
  std::vector<float> C(8 * 16);
  CHECK_THROWS_WITH_AS(gemm_f32_prepacked(8, 30, d.A.data(), 32, pb, 0.f, C.data(), 16),
                       doctest::Contains("B was packed with K=32"), std::invalid_argument);
}

}  // namespace
