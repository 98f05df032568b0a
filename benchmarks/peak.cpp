// benchmarks/peak.cpp — the machine's measured fp32 FMA peak: the register-only loops of
// peak_fma_*.cpp run on every thread at once; the best of many short trials is the peak (a peak is a
// maximum: slower trials are interference from other processes, not the machine).
#include <chrono>
#include <stdexcept>
#include <vector>

#include <omp.h>

#include "benchmarks/harness.h"
#include "benchmarks/runner.h"
#include "kernels/cpu.h"

namespace stacom::bench {

float fma_peak_loop_avx512(int64_t iterations, float seed);
float fma_peak_loop_avx2(int64_t iterations, float seed);

namespace {

// Generic: mul + add on 4-float SSE2 lanes the compiler vectorises; 8 accumulators × 4 lanes.
float fma_peak_loop_generic(int64_t iterations, float seed) {
  float acc[32];
  for (int i = 0; i < 32; ++i) acc[i] = seed + float(i);
  for (int64_t it = 0; it < iterations; ++it)
    for (int i = 0; i < 32; ++i) acc[i] = acc[i] * 0.999999f + 1e-7f;
  float s = 0;
  for (float v : acc) s += v;
  return s;
}

struct Loop {
  float (*run)(int64_t, float);
  double flops_per_iteration;
};

Loop loop_for(Isa isa) {
  switch (isa) {
    case Isa::Avx512:
      return {fma_peak_loop_avx512, 24.0 * 16 * 2};
    case Isa::Avx2:
      return {fma_peak_loop_avx2, 12.0 * 8 * 2};
    case Isa::Generic:
      break;
  }
  return {fma_peak_loop_generic, 32.0 * 2};
}

}  // namespace

PeakResult measure_fma_peak(int threads, const std::string& isa_wanted) {
  Isa isa = best_supported_isa(cpu_features());
  if (!isa_wanted.empty()) {
    const auto parsed = parse_isa(isa_wanted);
    if (!parsed || !isa_supported(*parsed)) throw std::runtime_error("peak: ISA " + isa_wanted + " not supported here");
    isa = *parsed;
  }
  const Loop loop = loop_for(isa);
  // Many short trials (≈ 1 ms each at AVX-512 peak): on a shared machine a short trial is more
  // likely to run undisturbed, and the best trial is the machine's peak.
  const int64_t iterations = 160'000;
  double best = 0;
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<float> sink(size_t(threads), 0.f);
    const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(threads)
    sink[size_t(omp_get_thread_num())] = loop.run(iterations, 1.f + float(omp_get_thread_num()));
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    do_not_optimise(sink.data());
    best = std::max(best, loop.flops_per_iteration * double(iterations) * threads / s * 1e-9);
  }
  return {best, isa_name(isa)};
}

}  // namespace stacom::bench
