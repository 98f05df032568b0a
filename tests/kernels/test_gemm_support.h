// tests/kernels/test_gemm_support.h — the products the prepacked-GEMM tests run (test_gemm_prepacked.cpp,
// test_gemm_strassen.cpp): a case's sizes and layout, its random operands, and the ISAs this CPU runs.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "kernels/cpu.h"
#include "kernels/gemm.h"

namespace stacom::test {

inline std::vector<Isa> supported_gemm_isas() {
  std::vector<Isa> out;
  for (Isa isa : {Isa::Generic, Isa::Avx2, Isa::Avx512})
    if (isa_supported(isa)) out.push_back(isa);
  return out;
}

// One product: A (M, lda), B stored (K, ldb) for Trans::No or (N, ldb) for Trans::Yes, C0 (M, ldc), bias (N).
struct GemmCase {
  int64_t M, N, K;
  Trans tb;
  int64_t pad;  // extra columns in every leading dimension
};

// A case's operands, uniform in [-1, 1) from the seed.
struct GemmData {
  GemmCase c;
  int64_t lda, ldb, ldc;
  std::vector<float> A, B, C0, bias;
  GemmData(const GemmCase& cs, uint64_t seed) : c(cs) {
    lda = c.K + c.pad;
    ldb = (c.tb == Trans::No ? c.N : c.K) + c.pad;
    ldc = c.N + c.pad;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    A.resize(size_t(c.M * lda));
    B.resize(size_t((c.tb == Trans::No ? c.K : c.N) * ldb));
    C0.resize(size_t(c.M * ldc));
    bias.resize(size_t(c.N));
    for (auto* v : {&A, &B, &C0, &bias})
      for (float& x : *v) x = u(rng);
  }
  // op(B)[k][j]
  float b(int64_t k, int64_t j) const { return c.tb == Trans::No ? B[size_t(k * ldb + j)] : B[size_t(j * ldb + k)]; }
  std::string str() const {
    return "M=" + std::to_string(c.M) + " N=" + std::to_string(c.N) + " K=" + std::to_string(c.K) +
           (c.tb == Trans::Yes ? " B transposed" : " B plain") + " pad=" + std::to_string(c.pad);
  }
};

}  // namespace stacom::test
