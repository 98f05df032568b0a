// kernels/ops/shape.h — data-movement kernels behind concat / slice / reshape / transpose / permute /
// gather (index_select), forward and backward side by side (float32; naive templates in
// reference/shape_ref.h). Only memory moves here: results are exact, so optimised and reference
// kernels agree bit for bit.
#pragma once

#include <array>
#include <cstdint>

#include "kernels/tensor.h"

namespace stacom {

// A strided 4-D walk: extents (padded with leading 1s) and element strides.
struct Strided4 {
  std::array<int64_t, 4> ext{1, 1, 1, 1};
  std::array<int64_t, 4> stride{0, 0, 0, 0};
  int64_t numel() const { return ext[0] * ext[1] * ext[2] * ext[3]; }
};
// The walk of a Tensor view in row-major index order.
Strided4 strided_of(const Tensor& t);

// dst (contiguous, walk.ext) = src[walk]  — materialises any view.
void gather_strided_f32(const float* src, const Strided4& walk, float* dst);
// dst[walk] += src (contiguous, walk.ext) — the backward of gather_strided; the walk must not
// visit an element twice (true for every view: slice, transpose, permute).
void scatter_add_strided_f32(const float* src, const Strided4& walk, float* dst);

// Concatenation along one dimension, each input seen as (outer, len_k·inner):
// y: (outer, Σ len_k · inner); inputs[k]: (outer, len_k · inner).
void concat_forward_f32(const float* const* inputs, const int64_t* lens, int count, int64_t outer, int64_t inner,
                        float* y);
// Inverts it: dx_k += the k-th block of dy (dxs[k] nullptr skips).
void concat_backward_f32(const float* dy, const int64_t* lens, int count, int64_t outer, int64_t inner,
                         float* const* dxs);

// index_select along a dimension: x: (outer, n, inner), index: (m) values in [0, n) → y: (outer, m, inner).
void index_select_forward_f32(const float* x, int64_t outer, int64_t n, int64_t inner, const int64_t* index, int64_t m,
                              float* y);
// Inverts it by scatter-add: dx[o, index[j], i] += dy[o, j, i], j ascending (repeated indices accumulate).
void index_select_backward_f32(const float* dy, int64_t outer, int64_t n, int64_t inner, const int64_t* index,
                               int64_t m, float* dx);

}  // namespace stacom
