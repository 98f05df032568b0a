// kernels/autodiff/elementwise.cpp — tape wrappers of kernels/ops/elementwise.h.
#include "kernels/autodiff/elementwise.h"

#include "kernels/autodiff/dense_support.h"

namespace stacom {

Var binary(Tape& tape, BinaryOp op, Var a, Var b) {
  const Tensor av = detail::contiguous_value(tape, a), bv = detail::contiguous_value(tape, b);
  const Broadcast bc = make_broadcast(av.shape(), bv.shape());
  Tensor y = tape.arena().alloc(bc.out_shape);  // y: (broadcast shape)
  binary_forward_f32(op, av.data(), bv.data(), bc, y.data());
  return tape.record(y, {a, b}, [op, a, b, av, bv, bc](Tape& t, const Tensor& dy) {
    Tensor* da = t.grad_for(a);
    Tensor* db = t.grad_for(b);
    binary_backward_f32(op, av.data(), bv.data(), dy.data(), bc, da ? da->data() : nullptr, db ? db->data() : nullptr);
  });
}

Var unary(Tape& tape, UnaryOp op, Var x, float p) {
  const Tensor xv = detail::contiguous_value(tape, x);
  Tensor y = tape.arena().alloc(xv.shape());  // y: (shape of x)
  unary_forward_f32(op, p, xv.data(), xv.numel(), y.data());
  return tape.record(y, {x}, [op, p, x, xv, y](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(x)) unary_backward_f32(op, p, xv.data(), y.data(), dy.data(), xv.numel(), dx->data());
  });
}

}  // namespace stacom
