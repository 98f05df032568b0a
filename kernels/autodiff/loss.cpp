// kernels/autodiff/loss.cpp — tape wrappers of kernels/ops/loss.h.
#include "kernels/autodiff/loss.h"

#include <stdexcept>
#include <string>

#include "kernels/autodiff/dense_support.h"

namespace stacom {

namespace {

Var loss(Tape& tape, LossKind kind, Var a, Var b, Reduction red) {
  const Tensor av = detail::contiguous_value(tape, a), bv = detail::contiguous_value(tape, b);
  if (av.shape() != bv.shape())
    throw std::invalid_argument(std::string(kind == LossKind::Mse ? "mse_loss" : "l1_loss") + ": shapes " +
                                av.shape().str() + " and " + bv.shape().str() + " differ");
  Tensor y = tape.arena().alloc(Shape{});  // y: () scalar
  y.data()[0] = loss_forward_f32(kind, red, av.data(), bv.data(), av.numel());
  return tape.record(y, {a, b}, [kind, red, a, b, av, bv](Tape& t, const Tensor& dy) {
    Tensor* da = t.grad_for(a);
    Tensor* db = t.grad_for(b);
    loss_backward_f32(kind, red, av.data(), bv.data(), av.numel(), dy.data()[0], da ? da->data() : nullptr,
                      db ? db->data() : nullptr);
  });
}

}  // namespace

Var mse_loss(Tape& tape, Var a, Var b, Reduction r) { return loss(tape, LossKind::Mse, a, b, r); }
Var l1_loss(Tape& tape, Var a, Var b, Reduction r) { return loss(tape, LossKind::L1, a, b, r); }

}  // namespace stacom
