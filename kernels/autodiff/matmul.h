// kernels/autodiff/matmul.h — tape op: batched matrix multiplication (kernels/ops/matmul.h).
#pragma once

#include "kernels/tape.h"
#include "kernels/tensor.h"

namespace stacom {

// C = op(A)·op(B) per batch item.  a: (..., M, K) (or (..., K, M) with transpose_a),
// b: (..., K, N) (or (..., N, K) with transpose_b) with the same leading dims as a, or 2-D and then
// shared by every batch item → c: (..., M, N). Gradients for both inputs.
Var matmul(Tape& tape, Var a, Var b, bool transpose_a = false, bool transpose_b = false);

}  // namespace stacom
