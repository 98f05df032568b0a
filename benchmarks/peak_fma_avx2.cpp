// benchmarks/peak_fma_avx2.cpp — a register-only loop of 256-bit FMAs (AVX2 + FMA), for the peak of
// code limited to AVX2. 12 accumulators + the two multiplicands fit the 16 ymm registers.
#include <immintrin.h>

#include <cstdint>

namespace stacom::bench {

constexpr int kPeakAccumulatorsAvx2 = 12;

// flops = iterations·12·8·2.
float fma_peak_loop_avx2(int64_t iterations, float seed) {
  __m256 acc[kPeakAccumulatorsAvx2];
  for (int i = 0; i < kPeakAccumulatorsAvx2; ++i) acc[i] = _mm256_set1_ps(seed + float(i));
  const __m256 x = _mm256_set1_ps(0.999999f), y = _mm256_set1_ps(1e-7f);
  for (int64_t it = 0; it < iterations; ++it) {
    // Fully unrolled so every accumulator lives in a register (a loop over the array would keep
    // them in memory and measure store-to-load forwarding instead of the FMA units).
#pragma GCC unroll 32
    for (int i = 0; i < kPeakAccumulatorsAvx2; ++i) acc[i] = _mm256_fmadd_ps(acc[i], x, y);
  }
  __m256 sum = acc[0];
  for (int i = 1; i < kPeakAccumulatorsAvx2; ++i) sum = _mm256_add_ps(sum, acc[i]);
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, sum);
  float total = 0;
  for (float v : lanes) total += v;
  return total;
}

}  // namespace stacom::bench
