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
// reductions overlaps the others' work (on short rows, e.g. attention's 129 logits, the reductions, not
// the exps, set the pace of a row alone). softmax_forward_f32 runs it on groups of four rows.
void softmax_rows_f32(const float* x, int64_t ldx, int64_t rows, int64_t n, float* y, int64_t ldy);  // dispatches
void softmax_rows_avx512(const float* x, int64_t ldx, int64_t rows, int64_t n, float* y, int64_t ldy);
// Softmax down the columns of a block, unnormalised: attention's transposed logits (one row per key,
// one column per query, attention.cpp). x: (rows, ld), 64-byte aligned, ld a multiple of the ISA's
// vector width (16 floats with AVX-512, 8 with AVX2: the GEMM kernels' NR are); in place, for columns c < cols, x[r][c] becomes e = exp(x[r][c] − m_c) with m_c the column's max (and at
// least 0 when zero_logit: one more logit 0, add_zero_attn's zero key, not stored), zero_e[c] =
// exp(0 − m_c) (0 without zero_logit) and inv_sum[c] = 1/(Σ_r e + zero_e[c]). Columns [cols, ld) become
// 0 with inv_sum = zero_e = 0. inv_sum, zero_e: (ld). A column with a NaN, a +inf, or only −inf logits
// (and no zero logit) gets NaN e's or sum: its softmax is NaN, as torch's. Each column's sums run over
// the rows in one fixed order.
void softmax_columns_f32(float* x, int64_t ld, int64_t rows, int64_t cols, bool zero_logit, float* inv_sum,
                         float* zero_e);  // dispatches
void softmax_columns_generic(float* x, int64_t ld, int64_t rows, int64_t cols, bool zero_logit, float* inv_sum,
                             float* zero_e);
void softmax_columns_avx512(float* x, int64_t ld, int64_t rows, int64_t cols, bool zero_logit, float* inv_sum,
                            float* zero_e);
void softmax_columns_avx2(float* x, int64_t ld, int64_t rows, int64_t cols, bool zero_logit, float* inv_sum,
                          float* zero_e);
// dx += y·(dy − Σ y·dy) for one row.
void softmax_backward_row_f32(const float* y, const float* dy, int64_t n, float* dx);  // dispatches
void softmax_backward_row_generic(const float* y, const float* dy, int64_t n, float* dx);
void softmax_backward_row_avx512(const float* y, const float* dy, int64_t n, float* dx);
void softmax_backward_row_avx2(const float* y, const float* dy, int64_t n, float* dx);

// Which variant the dispatching functions use: "avx512", "avx2" or "generic".
const char* softmax_variant();

}  // namespace stacom
