// kernels/ops/reduce.cpp — sum / mean reductions (see reduce.h).
#include "kernels/ops/reduce.h"

#include <cstddef>
#include <vector>

namespace stacom {

namespace {
constexpr int64_t kParallelMin = 1 << 15;
constexpr int64_t kBlock = 4096;  // full-reduction block; fixed, so the sum order never depends on threads
}  // namespace

void reduce_dim_forward_f32(const float* x, int64_t outer, int64_t n, int64_t inner, bool mean, float* y) {
  if (inner == 1) {
    // Reducing the last dimension: one contiguous row per output.
#pragma omp parallel for schedule(static) if (outer * n >= kParallelMin)
    for (int64_t o = 0; o < outer; ++o) {
      const float* row = x + o * n;  // row: (n)
      double acc = 0;
      for (int64_t j = 0; j < n; ++j) acc += double(row[j]);
      y[o] = float(mean ? acc / double(n) : acc);
    }
    return;
  }
  // Reducing a middle dimension: accumulate whole rows of `inner`, j ascending, in a double buffer.
#pragma omp parallel for schedule(static) if (outer * n * inner >= kParallelMin)
  for (int64_t o = 0; o < outer; ++o) {
    std::vector<double> acc(static_cast<size_t>(inner), 0.0);  // acc: (inner)
    for (int64_t j = 0; j < n; ++j) {
      const float* row = x + (o * n + j) * inner;  // row: (inner)
      for (int64_t i = 0; i < inner; ++i) acc[static_cast<size_t>(i)] += double(row[i]);
    }
    for (int64_t i = 0; i < inner; ++i)
      y[o * inner + i] = float(mean ? acc[static_cast<size_t>(i)] / double(n) : acc[static_cast<size_t>(i)]);
  }
}

void reduce_dim_backward_f32(const float* dy, int64_t outer, int64_t n, int64_t inner, bool mean, float* dx) {
  // Inverts y[o,i] = Σ_j x[o,j,i] (·1/n): every x[o,j,i] received dy[o,i] (·1/n).
  // Divides (rather than multiplying by a rounded 1/n) so each term is the correctly rounded dy/n.
  const float count = float(n);
#pragma omp parallel for schedule(static) if (outer * n * inner >= kParallelMin)
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t j = 0; j < n; ++j) {
      float* row = dx + (o * n + j) * inner;  // row: (inner)
      const float* g = dy + o * inner;        // g: (inner)
      for (int64_t i = 0; i < inner; ++i) row[i] += mean ? g[i] / count : g[i];
    }
}

float reduce_all_forward_f32(const float* x, int64_t count, bool mean) {
  const int64_t blocks = (count + kBlock - 1) / kBlock;
  std::vector<double> partial(static_cast<size_t>(blocks), 0.0);  // partial: (blocks)
#pragma omp parallel for schedule(static) if (count >= kParallelMin)
  for (int64_t b = 0; b < blocks; ++b) {
    const int64_t end = (b + 1) * kBlock < count ? (b + 1) * kBlock : count;
    double acc = 0;
    for (int64_t j = b * kBlock; j < end; ++j) acc += double(x[j]);
    partial[static_cast<size_t>(b)] = acc;
  }
  double total = 0;
  for (double p : partial) total += p;
  return float(mean && count > 0 ? total / double(count) : total);
}

void reduce_all_backward_f32(float dy, int64_t count, bool mean, float* dx) {
  // Inverts y = Σ_j x[j] (·1/count).
  const float g = mean && count > 0 ? float(double(dy) / double(count)) : dy;
#pragma omp parallel for schedule(static) if (count >= kParallelMin)
  for (int64_t j = 0; j < count; ++j) dx[j] += g;
}

}  // namespace stacom
