// kernels/autodiff/conv1d.cpp — tape wrapper of kernels/ops/conv1d.h.
#include "kernels/autodiff/conv1d.h"

#include <stdexcept>
#include <string>

#include "kernels/autodiff/dense_support.h"
#include "kernels/ops/conv1d.h"

namespace stacom {

Var conv1d(Tape& tape, Var x, const Tensor& weight, const Tensor& bias, int64_t stride, int64_t padding,
           int64_t dilation) {
  const Tensor xv = detail::contiguous_value(tape, x);
  const Shape& xs = xv.shape();
  if (xs.nd != 2 && xs.nd != 3)
    throw std::invalid_argument("conv1d: input must be (N, Cin, L) or (Cin, L), got " + xs.str());
  if (weight.ndim() != 3 || !weight.is_contiguous())
    throw std::invalid_argument("conv1d: weight must be a contiguous (Cout, Cin, k) tensor, got " +
                                weight.shape().str());
  Conv1dShape s;
  s.N = xs.nd == 3 ? xs.d[0] : 1;
  s.Cin = xs.d[xs.nd - 2];
  s.L = xs.d[xs.nd - 1];
  s.Cout = weight.dim(0);
  s.k = weight.dim(2);
  s.stride = stride;
  s.padding = padding;
  s.dilation = dilation;
  if (weight.dim(1) != s.Cin)
    throw std::invalid_argument("conv1d: input " + xs.str() + " has " + std::to_string(s.Cin) + " channels, weight " +
                                weight.shape().str() + " expects " + std::to_string(weight.dim(1)));
  if (stride < 1 || padding < 0 || dilation < 1 || s.k < 1)
    throw std::invalid_argument("conv1d: need stride ≥ 1, padding ≥ 0, dilation ≥ 1, k ≥ 1");
  if (!bias.empty() && bias.numel() != s.Cout)
    throw std::invalid_argument("conv1d: bias " + bias.shape().str() + " does not match Cout " +
                                std::to_string(s.Cout));
  const int64_t lout = s.out_len();
  if (lout < 1)
    throw std::invalid_argument("conv1d: kernel " + std::to_string(s.k) + " (dilation " + std::to_string(dilation) +
                                ") does not fit input length " + std::to_string(s.L) + " with padding " +
                                std::to_string(padding));
  Tensor y = tape.arena().alloc(xs.nd == 3 ? Shape{s.N, s.Cout, lout} : Shape{s.Cout, lout});  // y: (N, Cout, Lout)
  conv1d_forward_f32(s, xv.data(), weight.data(), bias.empty() ? nullptr : bias.data(), y.data());
  return tape.record(y, {x}, [x, s, weight](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(x)) conv1d_backward_input_f32(s, dy.data(), weight.data(), dx->data());
  });
}

}  // namespace stacom
