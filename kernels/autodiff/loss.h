// kernels/autodiff/loss.h — tape ops: the MSE and L1 losses (kernels/ops/loss.h).
#pragma once

#include "kernels/ops/loss.h"
#include "kernels/tape.h"

namespace stacom {

// torch F.mse_loss / F.l1_loss(a, b, reduction='mean'|'sum') → 0-D. Shapes must be equal.
Var mse_loss(Tape& tape, Var a, Var b, Reduction reduction = Reduction::Mean);
Var l1_loss(Tape& tape, Var a, Var b, Reduction reduction = Reduction::Mean);

}  // namespace stacom
