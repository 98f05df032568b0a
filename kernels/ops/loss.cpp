// kernels/ops/loss.cpp — MSE / L1 losses (see loss.h).
#include "kernels/ops/loss.h"

#include <cmath>
#include <cstddef>
#include <vector>

namespace stacom {

namespace {
constexpr int64_t kBlock = 4096;  // fixed partial-sum block (thread-count independent order)
constexpr int64_t kParallelMin = 1 << 15;
}  // namespace

float loss_forward_f32(LossKind kind, Reduction red, const float* a, const float* b, int64_t n) {
  const int64_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<double> partial(static_cast<size_t>(blocks), 0.0);  // partial: (blocks)
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
  for (int64_t blk = 0; blk < blocks; ++blk) {
    const int64_t end = (blk + 1) * kBlock < n ? (blk + 1) * kBlock : n;
    double acc = 0;
    for (int64_t i = blk * kBlock; i < end; ++i) {
      const double d = double(a[i]) - double(b[i]);
      acc += kind == LossKind::Mse ? d * d : std::fabs(d);
    }
    partial[static_cast<size_t>(blk)] = acc;
  }
  double total = 0;
  for (double p : partial) total += p;
  return float(red == Reduction::Mean && n > 0 ? total / double(n) : total);
}

void loss_backward_f32(LossKind kind, Reduction red, const float* a, const float* b, int64_t n, float g, float* da,
                       float* db) {
  // Inverts loss = Σ ℓ(a_i − b_i) (/n): d loss/d a_i = ℓ'(a_i − b_i) (/n) = −d loss/d b_i.
  const double scale = double(g) / (red == Reduction::Mean && n > 0 ? double(n) : 1.0);
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
  for (int64_t i = 0; i < n; ++i) {
    const float d = a[i] - b[i];
    const double dl = kind == LossKind::Mse ? 2.0 * double(d) : (d > 0.f ? 1.0 : (d < 0.f ? -1.0 : 0.0));
    const float ga = float(dl * scale);
    if (da) da[i] += ga;
    if (db) db[i] -= ga;
  }
}

}  // namespace stacom
