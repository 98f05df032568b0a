// kernels/autodiff/conv1d.h — tape op: 1-D convolution (torch F.conv1d, groups 1).
#pragma once

#include <cstdint>

#include "kernels/tape.h"
#include "kernels/tensor.h"

namespace stacom {

// x: (N, Cin, L) (or (Cin, L), unbatched as torch allows), weight: (Cout, Cin, k) contiguous,
// bias: (Cout) or empty → (N, Cout, Lout). Gradient for x only.
Var conv1d(Tape& tape, Var x, const Tensor& weight, const Tensor& bias = Tensor(), int64_t stride = 1,
           int64_t padding = 0, int64_t dilation = 1);

}  // namespace stacom
