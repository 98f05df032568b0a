// kernels/autodiff/softmax.cpp — the softmax tape op (see softmax.h).
#include "kernels/autodiff/softmax.h"

#include <stdexcept>

#include "kernels/ops/softmax.h"

namespace stacom {

Var softmax(Tape& tape, Var x) {
  const Tensor xv = tape.value(x).contiguous();  // x: (rows, n) viewed from any rank ≥ 1
  if (xv.ndim() < 1) throw std::invalid_argument("softmax: x must have at least one dimension");
  const int64_t n = xv.dim(-1), rows = n > 0 ? xv.numel() / n : 0;
  Tensor y = tape.arena().alloc(xv.shape());
  softmax_forward_f32(xv.data(), rows, n, y.data());
  return tape.record(y, {x}, [x, y, rows, n](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(x)) softmax_backward_f32(y.data(), dy.data(), rows, n, dx->data());
  });
}

}  // namespace stacom
