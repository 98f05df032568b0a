// kernels/autodiff/dense_support.h — small helpers shared by the tape wrappers of the dense op
// families (linear, matmul, elementwise, shape, reduce, activation, conv1d, embedding, loss).
#pragma once

#include <cstdint>
#include <string>

#include "kernels/tape.h"
#include "kernels/tensor.h"

namespace stacom::detail {

// The value of v with contiguous storage: the value itself, or a copy in the tape's arena.
Tensor contiguous_value(Tape& tape, Var v);
// A contiguous copy of any tensor view in the tape's arena (no copy when already contiguous).
Tensor contiguous_in_arena(Tape& tape, const Tensor& t);

// dim in [−nd, nd) → [0, nd); throws std::invalid_argument "<op>: dim d out of range for shape S".
int normalize_dim(const char* op, int dim, const Shape& shape);

// Product of extents [begin, end) of a shape.
int64_t extent_product(const Shape& s, int begin, int end);

}  // namespace stacom::detail
