// benchmarks/cases/peak.cpp — `peak`, `peak_avx512`, `peak_avx2`: the register-only fp32 FMA loops
// the harness uses as the machine's peak (peak_fraction of every other case is relative to the
// best of them × threads). Timed here like any case, so their spread is visible too.
#include <memory>
#include <vector>

#include <omp.h>

#include "benchmarks/harness.h"
#include "kernels/cpu.h"

namespace stacom::bench {
float fma_peak_loop_avx512(int64_t iterations, float seed);
float fma_peak_loop_avx2(int64_t iterations, float seed);
}  // namespace stacom::bench

namespace {

using namespace stacom;
using namespace stacom::bench;

constexpr int64_t kIterations = 1'000'000;

Case make_peak_case(const std::string& name, Isa isa) {
  Case c;
  c.name = name;
  const bool avx512 = isa == Isa::Avx512;
  c.description = std::string("register-only fp32 FMA loop, ") +
                  (avx512 ? "512-bit, 24 accumulators" : "256-bit, 12 accumulators") + ", on every thread";
  const double flops_per_thread = avx512 ? 24.0 * 16 * 2 * kIterations : 12.0 * 8 * 2 * kIterations;
  c.setup = [avx512](const Context& ctx) {
    auto sink = std::make_shared<std::vector<float>>(size_t(ctx.threads));
    const int threads = ctx.threads;
    return Work([sink, threads, avx512] {
#pragma omp parallel num_threads(threads)
      {
        const float seed = 1.f + float(omp_get_thread_num());
        (*sink)[size_t(omp_get_thread_num())] =
            avx512 ? fma_peak_loop_avx512(kIterations, seed) : fma_peak_loop_avx2(kIterations, seed);
      }
      do_not_optimise(sink->data());
    });
  };
  c.flops = flops_per_thread;
  c.kernel = [isa] { return std::string("fma_peak_") + isa_name(isa); };
  c.flops_per_thread = true;
  return c;
}

}  // namespace

STACOM_BENCH_CASES(peak) {
  std::vector<Case> cases;
  const Isa best = best_supported_isa(cpu_features());
  if (best == Isa::Generic) return cases;  // no FMA: the harness still measures a mul+add peak
  cases.push_back(make_peak_case("peak", best));
  if (isa_supported(Isa::Avx512)) cases.push_back(make_peak_case("peak_avx512", Isa::Avx512));
  if (isa_supported(Isa::Avx2)) cases.push_back(make_peak_case("peak_avx2", Isa::Avx2));
  return cases;
}
