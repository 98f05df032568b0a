// kernels/ops/reduce.h — sum and mean over one dimension or over everything, forward and
// input-gradient backward side by side (float32; naive templates in reference/reduce_ref.h).
//
// A reduction over dimension d of a contiguous tensor is seen as x: (outer, n, inner) → y: (outer, inner).
// Sums accumulate in double in ascending index order: more accurate than float32 at no cost for
// memory-bound loops, and the order is fixed, so results do not depend on the thread count (each
// output element is summed by one thread). The full reduction splits into fixed 4096-element
// blocks (block sums in double, added in block order), independent of the thread count too.
#pragma once

#include <cstdint>

namespace stacom {

// y[o, i] = Σ_j x[o, j, i]  (·1/n when mean).  x: (outer, n, inner), y: (outer, inner)
void reduce_dim_forward_f32(const float* x, int64_t outer, int64_t n, int64_t inner, bool mean, float* y);
// Inverts it: dx[o, j, i] += dy[o, i] (·1/n when mean).
void reduce_dim_backward_f32(const float* dy, int64_t outer, int64_t n, int64_t inner, bool mean, float* dx);

// Σ x (or the mean) over all count elements.
float reduce_all_forward_f32(const float* x, int64_t count, bool mean);
// Inverts it: dx[j] += dy (·1/count when mean).
void reduce_all_backward_f32(float dy, int64_t count, bool mean, float* dx);

}  // namespace stacom
