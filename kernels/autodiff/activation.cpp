// kernels/autodiff/activation.cpp — tape wrapper of kernels/ops/activation.h.
#include "kernels/autodiff/activation.h"

#include "kernels/autodiff/dense_support.h"

namespace stacom {

Var activation(Tape& tape, Var x, Activation act, float slope) {
  const Tensor xv = detail::contiguous_value(tape, x);
  Tensor y = tape.arena().alloc(xv.shape());  // y: (shape of x)
  activation_forward_f32(act, xv.data(), xv.numel(), y.data(), slope);
  return tape.record(y, {x}, [act, slope, x, xv, y](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(x))
      activation_backward_f32(act, xv.data(), y.data(), dy.data(), xv.numel(), dx->data(), slope);
  });
}

}  // namespace stacom
