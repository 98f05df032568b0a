// tests/kernels/test_gemm.cpp — the optimised GEMM (every ISA this CPU supports, every tile shape)
// against the naive gemm_ref<double>, its independence of the thread count, and its argument checks.
//
// Tolerances (both must hold):
//  1. the parity tolerance for a float32 forward, max|diff| ≤ 1e-5 · max|ref| over the output;
//  2. per element, the classic worst-case bound for a float32 sum of K products (Higham, "Accuracy
//     and Stability of Numerical Algorithms", §3.1): |ĉ − c| ≤ γ_n · (|α|·Σ_k|a_ik·b_kj| + |β|·|c0|)
//     with γ_n = n·u/(1 − n·u), u = 2⁻²⁴ and n = K + 3 (K products and sums, then α·, β·, +).
//     It scales with K and with each element's own magnitude, so a wrong small element cannot hide
//     behind a large max|ref|. The reference is exact up to double rounding (float inputs widened).
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "kernels/cpu.h"
#include "kernels/gemm.h"
#include "kernels/gemm/gemm_internal.h"
#include "tests/test_support.h"

using namespace stacom;

namespace {

struct Problem {
  Trans ta = Trans::No, tb = Trans::No;
  int64_t M = 0, N = 0, K = 0;
  int64_t lda = 0, ldb = 0, ldc = 0;
  float alpha = 1.f, beta = 0.f;
  std::vector<float> A, B, C0;  // stored shapes: A (M,K) or (K,M); B (K,N) or (N,K); C (M, ldc)
};

const char* trans_name(Trans t) { return t == Trans::No ? "N" : "T"; }

std::string describe(const Problem& p) {
  char b[160];
  std::snprintf(b, sizeof b, "%s%s M=%lld N=%lld K=%lld lda=%lld ldb=%lld ldc=%lld alpha=%g beta=%g", trans_name(p.ta),
                trans_name(p.tb), (long long)p.M, (long long)p.N, (long long)p.K, (long long)p.lda, (long long)p.ldb,
                (long long)p.ldc, p.alpha, p.beta);
  return b;
}

// Values uniform in ±scale; `pad` extra columns in every leading dimension (filled with garbage
// the GEMM must not read into C).
Problem make_problem(Trans ta, Trans tb, int64_t M, int64_t N, int64_t K, float alpha, float beta, uint64_t seed,
                     float scale = 1e4f, int64_t pad = 0) {
  Problem p;
  p.ta = ta;
  p.tb = tb;
  p.M = M;
  p.N = N;
  p.K = K;
  p.alpha = alpha;
  p.beta = beta;
  const int64_t a_rows = ta == Trans::No ? M : K, a_cols = ta == Trans::No ? K : M;
  const int64_t b_rows = tb == Trans::No ? K : N, b_cols = tb == Trans::No ? N : K;
  p.lda = a_cols + pad;
  p.ldb = b_cols + pad;
  p.ldc = N + pad;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  p.A.resize(size_t(a_rows * p.lda));
  p.B.resize(size_t(b_rows * p.ldb));
  p.C0.resize(size_t(M * p.ldc));
  for (float& x : p.A) x = u(rng);
  for (float& x : p.B) x = u(rng);
  for (float& x : p.C0) x = u(rng);
  return p;
}

struct Reference {
  std::vector<double> C;      // C: (M, ldc), alpha·op(A)·op(B) + beta·C0 in double
  std::vector<double> bound;  // bound: (M, ldc), tolerance 2 of the file comment per element
};

Reference reference(const Problem& p) {
  std::vector<double> A(p.A.begin(), p.A.end()), B(p.B.begin(), p.B.end()), C(p.C0.begin(), p.C0.end());
  gemm_ref<double>(p.ta, p.tb, p.M, p.N, p.K, double(p.alpha), A.data(), p.lda, B.data(), p.ldb, double(p.beta),
                   C.data(), p.ldc);
  for (double& x : A) x = std::fabs(x);
  for (double& x : B) x = std::fabs(x);
  std::vector<double> S(C.size(), 0.0);  // S: Σ_k |a_ik·b_kj|
  gemm_ref<double>(p.ta, p.tb, p.M, p.N, p.K, 1.0, A.data(), p.lda, B.data(), p.ldb, 0.0, S.data(), p.ldc);
  const double u = std::ldexp(1.0, -24), n = double(p.K + 3), gamma = n * u / (1 - n * u);
  Reference r;
  r.C = std::move(C);
  r.bound.resize(S.size());
  for (size_t i = 0; i < S.size(); ++i)
    r.bound[i] = gamma * (std::fabs(double(p.alpha)) * S[i] + std::fabs(double(p.beta)) * std::fabs(double(p.C0[i]))) +
                 std::numeric_limits<float>::denorm_min();
  return r;
}

// Checks C (M, ldc) against the reference on the M×N part, and that the padding columns of C were
// left as they were.
void check_against(const Problem& p, const Reference& r, const std::vector<float>& C, const std::string& who) {
  double max_diff = 0, max_ref = 0, worst_ratio = 0;
  int64_t worst = -1;
  bool padding_intact = true;
  for (int64_t i = 0; i < p.M; ++i) {
    for (int64_t j = 0; j < p.ldc; ++j) {
      const size_t e = size_t(i * p.ldc + j);
      if (j >= p.N) {
        padding_intact &= (std::memcmp(&C[e], &p.C0[e], sizeof(float)) == 0);
        continue;
      }
      const double d = std::fabs(double(C[e]) - r.C[e]);
      const double ratio = std::isnan(d) ? INFINITY : d / r.bound[e];
      if (ratio > worst_ratio) {
        worst_ratio = ratio;
        worst = int64_t(e);
      }
      max_diff = std::max(max_diff, std::isnan(d) ? INFINITY : d);
      max_ref = std::max(max_ref, std::fabs(r.C[e]));
    }
  }
  INFO(who << " " << describe(p) << ": max|diff|=" << max_diff << " max|ref|=" << max_ref
           << " worst diff/bound=" << worst_ratio << " at " << worst);
  CHECK(max_diff <= 1e-5 * max_ref);
  CHECK(worst_ratio <= 1.0);
  CHECK(padding_intact);
}

std::vector<Isa> supported_isas() {
  std::vector<Isa> out;
  for (Isa isa : {Isa::Generic, Isa::Avx2, Isa::Avx512})
    if (isa_supported(isa)) out.push_back(isa);
  return out;
}

std::vector<const gemm_detail::GemmKernel*> supported_kernel_variants() {
  std::vector<const gemm_detail::GemmKernel*> out;
  for (const auto& k : gemm_detail::gemm_kernel_variants_generic()) out.push_back(&k);
  if (isa_supported(Isa::Avx2))
    for (const auto& k : gemm_detail::gemm_kernel_variants_avx2()) out.push_back(&k);
  if (isa_supported(Isa::Avx512))
    for (const auto& k : gemm_detail::gemm_kernel_variants_avx512()) out.push_back(&k);
  return out;
}

constexpr Trans kTrans[2] = {Trans::No, Trans::Yes};

// alpha/beta combinations cycled over the shapes (1/0 is the linear layer's).
constexpr float kAlphaBeta[][2] = {{1.f, 0.f}, {0.5f, -2.f}, {-1.5f, 1.f}, {1.f, 1.f}};

// Runs every ISA through the public entry and every tile shape through the packed driver directly
// (so even 1×1×1 exercises the packed edge code), each against one reference.
void check_all_kernels(const Problem& p) {
  const Reference r = reference(p);
  for (Isa isa : supported_isas()) {
    std::vector<float> C = p.C0;
    gemm_f32_isa(isa, p.ta, p.tb, p.M, p.N, p.K, p.alpha, p.A.data(), p.lda, p.B.data(), p.ldb, p.beta, C.data(),
                 p.ldc);
    check_against(p, r, C, std::string("gemm_f32_isa(") + isa_name(isa) + ")");
  }
  if (p.K == 0) return;
  for (const gemm_detail::GemmKernel* k : supported_kernel_variants()) {
    std::vector<float> C = p.C0;
    gemm_detail::gemm_packed(*k, p.ta, p.tb, p.M, p.N, p.K, p.alpha, p.A.data(), p.lda, p.B.data(), p.ldb, p.beta,
                             C.data(), p.ldc);
    check_against(p, r, C, k->name);
  }
}

}  // namespace

TEST_CASE("gemm: cpu dispatch names a kernel of the active ISA") {
  const std::string name = gemm_f32_kernel_name();
  MESSAGE("active gemm kernel: " << name << " (isa " << std::string(isa_name(active_isa())) << ")");
  CHECK(name.find(std::string("gemm_f32_") + isa_name(active_isa()) + "_") == 0);
  for (Isa isa : supported_isas())
    CHECK(std::string(gemm_f32_kernel_name(isa)).find(isa_name(isa)) != std::string::npos);
}

TEST_CASE("gemm: every kernel vs gemm_ref<double> on sizes 1, 3, 17, 255, all transpositions") {
  const int64_t sizes[] = {1, 3, 17, 255};
  uint64_t seed = 1;
  int combo = 0;
  for (int64_t M : sizes)
    for (int64_t N : sizes)
      for (int64_t K : sizes)
        for (Trans ta : kTrans)
          for (Trans tb : kTrans) {
            // The 255³ products take long in the double reference: one transposition pair each.
            if (M == 255 && N == 255 && K == 255 && (ta != tb)) continue;
            const auto& ab = kAlphaBeta[combo++ % 4];
            check_all_kernels(make_problem(ta, tb, M, N, K, ab[0], ab[1], seed++));
          }
}

TEST_CASE("gemm: every kernel vs gemm_ref<double> with 1000 and odd combinations") {
  struct Shape3 {
    int64_t M, N, K;
  };
  const Shape3 shapes[] = {{1000, 17, 255}, {17, 1000, 255}, {255, 3, 1000},  {3, 255, 1000},
                           {1000, 255, 17}, {129, 1000, 33}, {1000, 1, 1000}, {1, 1000, 1000},
                           {31, 47, 321},   {64, 96, 640},   {2, 700, 9},     {257, 130, 300}};
  uint64_t seed = 1000;
  int combo = 0;
  for (const Shape3& s : shapes)
    for (Trans ta : kTrans)
      for (Trans tb : kTrans) {
        const auto& ab = kAlphaBeta[combo++ % 4];
        check_all_kernels(make_problem(ta, tb, s.M, s.N, s.K, ab[0], ab[1], seed++));
      }
}

TEST_CASE("gemm: leading dimensions larger than the rows, and padding left untouched") {
  uint64_t seed = 5000;
  for (Trans ta : kTrans)
    for (Trans tb : kTrans) {
      check_all_kernels(make_problem(ta, tb, 37, 53, 301, 1.f, 0.f, seed++, 1e4f, /*pad=*/5));
      check_all_kernels(make_problem(ta, tb, 100, 65, 64, -0.75f, 0.25f, seed++, 1e4f, /*pad=*/3));
    }
}

TEST_CASE("gemm: values spanning eight orders of magnitude, per-element bound") {
  // Entries ±10^U(-4, 4): sums mix large and tiny terms; the per-element bound is what bites.
  for (Trans ta : kTrans)
    for (Trans tb : kTrans) {
      Problem p = make_problem(ta, tb, 45, 70, 500, 1.f, 0.f, 7000 + int(ta) * 2 + int(tb));
      std::mt19937_64 rng(99);
      std::uniform_real_distribution<float> e(-4.f, 4.f);
      std::bernoulli_distribution sign(0.5);
      for (auto* v : {&p.A, &p.B})
        for (float& x : *v) x = (sign(rng) ? -1.f : 1.f) * std::pow(10.f, e(rng));
      check_all_kernels(p);
    }
}

TEST_CASE("gemm: K = 0 gives beta·C, and beta = 0 never reads C (NaN stays out)") {
  for (Isa isa : supported_isas()) {
    std::vector<float> C(6 * 7, std::numeric_limits<float>::quiet_NaN());
    const std::vector<float> A(6 * 4, 1.f), B(4 * 7, 2.f);
    gemm_f32_isa(isa, Trans::No, Trans::No, 6, 7, 4, 1.f, A.data(), 4, B.data(), 7, 0.f, C.data(), 7);
    for (float c : C) CHECK(c == 8.f);
    std::vector<float> big_c(300 * 200, std::numeric_limits<float>::quiet_NaN());
    const std::vector<float> big_a(300 * 50, 0.5f), big_b(50 * 200, 0.25f);
    gemm_f32_isa(isa, Trans::No, Trans::No, 300, 200, 50, 2.f, big_a.data(), 50, big_b.data(), 200, 0.f, big_c.data(),
                 200);
    for (float c : big_c) CHECK(c == 12.5f);

    std::vector<float> c0 = {1.f, 2.f, 3.f, 4.f};
    gemm_f32_isa(isa, Trans::No, Trans::No, 2, 2, 0, 1.f, nullptr, 1, nullptr, 2, 3.f, c0.data(), 2);
    CHECK(c0 == std::vector<float>{3.f, 6.f, 9.f, 12.f});
    std::vector<float> c1(4, std::numeric_limits<float>::quiet_NaN());
    gemm_f32_isa(isa, Trans::No, Trans::No, 2, 2, 0, 1.f, nullptr, 1, nullptr, 2, 0.f, c1.data(), 2);
    CHECK(c1 == std::vector<float>(4, 0.f));
  }
}

TEST_CASE("gemm: the velocity network's shapes (rows 256, y = x·Wᵀ)") {
  // (out, in) of the release's linear layers: 512×512, 1024×512 and 512×1024 (MLP up/down), 1536×512 (qkv).
  struct Weight {
    int64_t out, in;
  };
  const Weight weights[] = {{512, 512}, {1024, 512}, {512, 1024}, {1536, 512}};
  uint64_t seed = 9000;
  for (const Weight& w : weights) {
    Problem p = make_problem(Trans::No, Trans::Yes, 256, w.out, w.in, 1.f, 0.f, seed++, 1.f);
    const Reference r = reference(p);
    for (Isa isa : supported_isas()) {
      std::vector<float> C = p.C0;
      gemm_f32_isa(isa, Trans::No, Trans::Yes, p.M, p.N, p.K, 1.f, p.A.data(), p.lda, p.B.data(), p.ldb, 0.f, C.data(),
                   p.ldc);
      check_against(p, r, C, std::string("model shape, ") + isa_name(isa));
    }
  }
}

TEST_CASE("gemm: 1 vs 2 threads give the same bits, every ISA") {
  struct Shape3 {
    int64_t M, N, K;
  };
  const Shape3 shapes[] = {{256, 512, 512}, {256, 1536, 512}, {256, 512, 1024}, {255, 1000, 17},
                           {1000, 33, 700}, {64, 4100, 40},   {17, 3, 1000}};
  const int saved = omp_get_max_threads();
  uint64_t seed = 11000;
  for (const Shape3& s : shapes)
    for (Trans ta : kTrans)
      for (Trans tb : kTrans) {
        const Problem p = make_problem(ta, tb, s.M, s.N, s.K, 0.5f, 1.f, seed++);
        for (Isa isa : supported_isas()) {
          std::vector<float> one = p.C0, two = p.C0;
          omp_set_num_threads(1);
          gemm_f32_isa(isa, ta, tb, p.M, p.N, p.K, p.alpha, p.A.data(), p.lda, p.B.data(), p.ldb, p.beta, one.data(),
                       p.ldc);
          omp_set_num_threads(2);
          gemm_f32_isa(isa, ta, tb, p.M, p.N, p.K, p.alpha, p.A.data(), p.lda, p.B.data(), p.ldb, p.beta, two.data(),
                       p.ldc);
          INFO(std::string(isa_name(isa)) << " " << describe(p));
          CHECK(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)) == 0);
        }
      }
  omp_set_num_threads(saved);
}

TEST_CASE("gemm: calls from inside a parallel region (one thread each) agree with a serial call") {
  const Problem p = make_problem(Trans::No, Trans::Yes, 128, 384, 256, 1.f, 0.f, 12345, 1.f);
  std::vector<float> serial = p.C0;
  gemm_f32(p.ta, p.tb, p.M, p.N, p.K, 1.f, p.A.data(), p.lda, p.B.data(), p.ldb, 0.f, serial.data(), p.ldc);
  std::vector<std::vector<float>> outs(4, p.C0);
#pragma omp parallel for num_threads(2)
  for (int r = 0; r < 4; ++r)
    gemm_f32(p.ta, p.tb, p.M, p.N, p.K, 1.f, p.A.data(), p.lda, p.B.data(), p.ldb, 0.f, outs[size_t(r)].data(), p.ldc);
  for (const auto& o : outs) CHECK(std::memcmp(o.data(), serial.data(), o.size() * sizeof(float)) == 0);
}

TEST_CASE("gemm: bad arguments are clear errors, not crashes") {
  std::vector<float> A(12, 1.f), B(12, 1.f), C(12, 0.f);
  CHECK_THROWS_AS(gemm_f32(Trans::No, Trans::No, -1, 3, 4, 1.f, A.data(), 4, B.data(), 3, 0.f, C.data(), 3),
                  std::invalid_argument);
  CHECK_THROWS_WITH(gemm_f32(Trans::No, Trans::No, 3, 3, 4, 1.f, A.data(), 2, B.data(), 3, 0.f, C.data(), 3),
                    doctest::Contains("lda"));
  CHECK_THROWS_WITH(gemm_f32(Trans::No, Trans::Yes, 3, 3, 4, 1.f, A.data(), 4, B.data(), 3, 0.f, C.data(), 3),
                    doctest::Contains("ldb"));
  CHECK_THROWS_WITH(gemm_f32(Trans::No, Trans::No, 3, 4, 3, 1.f, A.data(), 3, B.data(), 4, 0.f, C.data(), 3),
                    doctest::Contains("ldc"));
  CHECK_THROWS_AS(gemm_f32(Trans::No, Trans::No, 3, 3, 4, 1.f, nullptr, 4, B.data(), 3, 0.f, C.data(), 3),
                  std::invalid_argument);
  for (Isa isa : {Isa::Avx2, Isa::Avx512})
    if (!isa_supported(isa))
      CHECK_THROWS_AS(gemm_f32_isa(isa, Trans::No, Trans::No, 1, 1, 1, 1.f, A.data(), 1, B.data(), 1, 0.f, C.data(), 1),
                      std::invalid_argument);
}

TEST_CASE(
    "gemm: micro_strided_a (A read in place with its k steps a_step apart) = micro on the packed copy, bit for bit") {
  // The attention core's P·v reads its A panel straight out of a wider block (attention.cpp): every
  // tile shape, a_step of MR and wider, partial rows and columns, beta 0 and 1.
  uint64_t seed = 9100;
  for (const gemm_detail::GemmKernel* k : supported_kernel_variants()) {
    CAPTURE(std::string(k->name));
    const int MR = k->mr, NR = k->nr;
    for (int64_t kc : {1, 7, 64, 129})
      for (int64_t a_step : {int64_t(MR), int64_t(MR) + 3, int64_t(2 * NR)}) {
        CAPTURE(kc);
        CAPTURE(a_step);
        // block: (kc, a_step) with the panel's MR lanes at column offset 0 of every k step.
        const Tensor block = test::random_tensor({kc * a_step + MR}, ++seed);
        std::vector<float> packed(size_t(kc * MR));
        for (int64_t s = 0; s < kc; ++s)
          for (int i = 0; i < MR; ++i) packed[size_t(s * MR + i)] = block.data()[s * a_step + i];
        const Tensor bp = test::random_tensor({kc * NR}, ++seed);  // a B panel (kc, NR), 64-byte aligned
        for (int m : {MR, std::max(1, MR - 3)})
          for (int n : {NR, std::max(1, NR - 5)})
            for (float beta : {0.f, 1.f}) {
              CAPTURE(beta);
              CAPTURE(m);
              CAPTURE(n);
              const int64_t ldc = NR + 2;
              const Tensor c0 = test::random_tensor({MR * ldc}, ++seed);
              std::vector<float> want(c0.data(), c0.data() + c0.numel()), got = want;
              k->micro(kc, packed.data(), bp.data(), want.data(), ldc, m, n, 0.75f, beta, nullptr, nullptr);
              k->micro_strided_a(kc, block.data(), a_step, bp.data(), got.data(), ldc, m, n, 0.75f, beta);
              CHECK(std::memcmp(want.data(), got.data(), sizeof(float) * want.size()) == 0);
            }
      }
  }
}
