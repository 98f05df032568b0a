// kernels/autodiff/layer_norm.h — the tape op of layer normalisation over the last dimension
// (nn.LayerNorm semantics; kernels in kernels/ops/layer_norm.h).
#pragma once

#include "kernels/tape.h"

namespace stacom {

// y = LN(x)·γ + β over x's last dimension d. gamma, beta: (d), or empty Tensors for a non-affine LN
// (AdaLN: eps 1e-6; the release's affine LNs: eps 1e-5). Saves μ and r per row; the backward adds
// d(loss)/dx into x's accumulator.
Var layer_norm(Tape& tape, Var x, const Tensor& gamma, const Tensor& beta, float eps);

}  // namespace stacom
