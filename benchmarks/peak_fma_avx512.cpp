// benchmarks/peak_fma_avx512.cpp — a register-only loop of 512-bit FMAs, for the machine's fp32 peak.
// 24 independent accumulators: enough to cover FMA latency (4-5 cycles) × 2 FMA pipes with margin,
// and few enough to stay in the 32 zmm registers with the two multiplicands.
#include <immintrin.h>

#include <cstdint>

namespace stacom::bench {

constexpr int kPeakAccumulatorsAvx512 = 24;

// Runs `iterations` rounds of kPeakAccumulatorsAvx512 FMAs on 16 floats; flops = iterations·24·16·2.
float fma_peak_loop_avx512(int64_t iterations, float seed) {
  __m512 acc[kPeakAccumulatorsAvx512];
  for (int i = 0; i < kPeakAccumulatorsAvx512; ++i) acc[i] = _mm512_set1_ps(seed + float(i));
  // x·acc + y with x slightly below 1 keeps the values bounded (no overflow, no denormals).
  const __m512 x = _mm512_set1_ps(0.999999f), y = _mm512_set1_ps(1e-7f);
  for (int64_t it = 0; it < iterations; ++it) {
    // Fully unrolled so every accumulator lives in a register (a loop over the array would keep
    // them in memory and measure store-to-load forwarding instead of the FMA units).
#pragma GCC unroll 32
    for (int i = 0; i < kPeakAccumulatorsAvx512; ++i) acc[i] = _mm512_fmadd_ps(acc[i], x, y);
  }
  __m512 sum = acc[0];
  for (int i = 1; i < kPeakAccumulatorsAvx512; ++i) sum = _mm512_add_ps(sum, acc[i]);
  // (A store and a scalar sum rather than _mm512_reduce_add_ps, which trips GCC 12's -Wuninitialized.)
  alignas(64) float lanes[16];
  _mm512_store_ps(lanes, sum);
  float total = 0;
  for (float v : lanes) total += v;
  return total;
}

}  // namespace stacom::bench
