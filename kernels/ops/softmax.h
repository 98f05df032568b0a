// kernels/ops/softmax.h — numerically stable softmax over the last dimension (F.softmax(x, -1)),
// float32 forward and input-gradient backward. The naive templates are in reference/softmax_ref.h.
//
//   y_j = exp(x_j − m) / Σ_k exp(x_k − m),  m = max_k x_k
//
// −inf entries (masked logits) give exactly 0; a row that is −inf everywhere gives NaN, as torch
// does (callers such as attention reject such rows before they get here). NaN inputs propagate.
// The AVX-512 and AVX2 kernels use their own vector exp (Cephes' expf polynomial, ≤ 2 ulp on the
// reduced range; see softmax_avx512.cpp, softmax_avx2.cpp). Each row is computed by one thread in a fixed order.
#pragma once

#include <cstdint>

namespace stacom {

// x, y: (rows, n) contiguous; y may be x (in place).
void softmax_forward_f32(const float* x, int64_t rows, int64_t n, float* y);

// Inverts y = exp(x − m)/Σexp(x − m):  dx_j += y_j·(dy_j − Σ_k y_k·dy_k). ADDS into dx.
// y: the forward's output, dy, dx: (rows, n).
void softmax_backward_f32(const float* y, const float* dy, int64_t rows, int64_t n, float* dx);

// One row; the variants behind the dispatch, exposed for tests, benchmarks and fused callers
// (attention). y may be x.
void softmax_row_f32(const float* x, int64_t n, float* y);  // dispatches
void softmax_row_generic(const float* x, int64_t n, float* y);
void softmax_row_avx512(const float* x, int64_t n, float* y);
void softmax_row_avx2(const float* x, int64_t n, float* y);
// Several rows at once, row i at x + i·ldx and y + i·ldy (y may be x): the same bits as softmax_row_f32
// on each row. The AVX-512 kernel interleaves four rows, so that the latency of one row's max and sum
// reductions overlaps the others' work (attention softmaxes short rows, 129 logits: there the
// reductions, not the exps, set the pace of a row alone).
void softmax_rows_f32(const float* x, int64_t ldx, int64_t rows, int64_t n, float* y, int64_t ldy);  // dispatches
void softmax_rows_avx512(const float* x, int64_t ldx, int64_t rows, int64_t n, float* y, int64_t ldy);
// dx += y·(dy − Σ y·dy) for one row.
void softmax_backward_row_f32(const float* y, const float* dy, int64_t n, float* dx);  // dispatches
void softmax_backward_row_generic(const float* y, const float* dy, int64_t n, float* dx);
void softmax_backward_row_avx512(const float* y, const float* dy, int64_t n, float* dx);
void softmax_backward_row_avx2(const float* y, const float* dy, int64_t n, float* dx);

// Which variant the dispatching functions use: "avx512", "avx2" or "generic".
const char* softmax_variant();

}  // namespace stacom
