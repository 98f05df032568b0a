// kernels/autodiff/softmax.h — the tape op of the stable softmax over the last dimension
// (F.softmax(x, -1); kernels in kernels/ops/softmax.h).
#pragma once

#include "kernels/tape.h"

namespace stacom {

// y = softmax(x) over x's last dimension. Saves y; the backward adds y·(dy − Σ y·dy) into x's accumulator.
Var softmax(Tape& tape, Var x);

}  // namespace stacom
