// kernels/autodiff/linear.h — tape op: the linear layer (kernels/ops/linear.h).
#pragma once

#include "kernels/tape.h"
#include "kernels/tensor.h"

namespace stacom {

// y = x·Wᵀ + b over the last dim.  x: (..., in), weight: (out, in) contiguous, bias: (out) or an
// empty Tensor → y: (..., out). Gradient for x only (weights are constants).
Var linear(Tape& tape, Var x, const Tensor& weight, const Tensor& bias = Tensor());

}  // namespace stacom
