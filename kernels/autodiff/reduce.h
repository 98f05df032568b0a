// kernels/autodiff/reduce.h — tape ops: sum / mean over one dim or over everything.
#pragma once

#include "kernels/tape.h"

namespace stacom {

// Over dim (negative counts from the end); keepdim keeps it with extent 1, as torch does.
Var sum(Tape& tape, Var x, int dim, bool keepdim = false);
Var mean(Tape& tape, Var x, int dim, bool keepdim = false);
// Over every element → a 0-D scalar.
Var sum_all(Tape& tape, Var x);
Var mean_all(Tape& tape, Var x);

}  // namespace stacom
