// kernels/autodiff/shape.h — tape ops that move data: concat, slice, select, reshape, transpose,
// permute, index_select. Outputs are views of the input where that needs no copy (reshape of a
// contiguous value, a slice that stays contiguous), contiguous copies in the tape's arena otherwise;
// backward always adds into the input's (contiguous) gradient at the matching positions.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/tape.h"
#include "kernels/tensor.h"

namespace stacom {

// Inputs agree on every dim but `dim`; result extent along dim is the sum.
Var concat(Tape& tape, const std::vector<Var>& inputs, int dim);
// x[..., begin:end, ...] along dim.
Var slice(Tape& tape, Var x, int dim, int64_t begin, int64_t end);
// x[..., index, ...]: drops dim.
Var select(Tape& tape, Var x, int dim, int64_t index);
// Same elements, new shape (one extent may be −1).
Var reshape(Tape& tape, Var x, const Shape& shape);
Var transpose(Tape& tape, Var x, int dim_a, int dim_b);
// Output dim i is input dim order[i] (torch.permute).
Var permute(Tape& tape, Var x, const std::vector<int>& order);
// torch.index_select(x, dim, index): y's dim holds x[..., index[j], ...]; repeated indices allowed.
Var index_select(Tape& tape, Var x, int dim, const std::vector<int64_t>& index);

}  // namespace stacom
