// kernels/autodiff/embedding.h — the sinusoidal embeddings (kernels/ops/embedding.h) as a tape op and
// a constant table.
#pragma once

#include <cstdint>

#include "kernels/tape.h"
#include "kernels/tensor.h"

namespace stacom {

// The interleaved positional-encoding table pe: (max_len, d) (a constant: add it with add()).
Tensor positional_encoding_table(int64_t max_len, int64_t d);

// SinusoidalPosEmb(dim): t: (n) or () → (n, dim) or (dim) = [sin(t·f), cos(t·f)]. Gradient for t.
Var timestep_embedding(Tape& tape, Var t, int64_t dim);

}  // namespace stacom
