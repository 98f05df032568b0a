// kernels/ops/loss.h — MSE and L1 losses between two equal-shaped arrays with 'mean' or 'sum'
// reduction (torch F.mse_loss / F.l1_loss), forward and input-gradient backward side by side
// (float32; naive templates in reference/loss_ref.h). Sums accumulate in double over fixed blocks,
// so the value does not depend on the thread count.
#pragma once

#include <cstdint>

namespace stacom {

enum class LossKind : uint8_t { Mse, L1 };
enum class Reduction : uint8_t { Mean, Sum };

// Σ (a − b)² or Σ |a − b| over n elements (divided by n for Mean).
float loss_forward_f32(LossKind kind, Reduction red, const float* a, const float* b, int64_t n);
// Inverts it for g = d(loss): da += g·∂/∂a, db += g·∂/∂b (= −∂/∂a); nullptr skips.
// MSE: ∂/∂a = 2(a − b)/n;  L1: ∂/∂a = sign(a − b)/n with sign(0) = 0 (torch's rule); n → 1 for Sum.
void loss_backward_f32(LossKind kind, Reduction red, const float* a, const float* b, int64_t n, float g, float* da,
                       float* db);

}  // namespace stacom
