// kernels/autodiff/linear.cpp — tape wrapper of kernels/ops/linear.h.
#include "kernels/autodiff/linear.h"

#include <stdexcept>
#include <string>

#include "kernels/autodiff/dense_support.h"
#include "kernels/ops/linear.h"

namespace stacom {

Var linear(Tape& tape, Var x, const Tensor& weight, const Tensor& bias) {
  const Shape& xs = tape.value(x).shape();
  if (weight.ndim() != 2 || !weight.is_contiguous())
    throw std::invalid_argument("linear: weight must be a contiguous (out, in) matrix, got " + weight.shape().str());
  const int64_t out = weight.dim(0), in = weight.dim(1);
  if (xs.nd < 1 || xs.d[xs.nd - 1] != in)
    throw std::invalid_argument("linear: input " + xs.str() + " does not end in in_features " + std::to_string(in) +
                                " of weight " + weight.shape().str());
  if (!bias.empty() && (bias.numel() != out || !bias.is_contiguous()))
    throw std::invalid_argument("linear: bias " + bias.shape().str() + " does not match out_features " +
                                std::to_string(out));
  const Tensor xv = detail::contiguous_value(tape, x);  // xv: (rows, in)
  const int64_t rows = xv.numel() / (in == 0 ? 1 : in);
  Shape ys = xs;
  ys.d[ys.nd - 1] = out;
  Tensor y = tape.arena().alloc(ys);  // y: (rows, out)
  linear_forward_f32(xv.data(), weight.data(), bias.empty() ? nullptr : bias.data(), rows, in, out, y.data());
  return tape.record(y, {x}, [x, weight, rows, in, out](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(x)) linear_backward_input_f32(dy.data(), weight.data(), rows, in, out, dx->data());
  });
}

}  // namespace stacom
