// kernels/autodiff/reduce.cpp — tape wrappers of kernels/ops/reduce.h.
#include "kernels/autodiff/reduce.h"

#include "kernels/autodiff/dense_support.h"
#include "kernels/ops/reduce.h"

namespace stacom {

namespace {

Var reduce_dim(Tape& tape, Var x, int dim, bool keepdim, bool is_mean) {
  const Tensor xv = detail::contiguous_value(tape, x);
  const Shape& xs = xv.shape();
  const int d = detail::normalize_dim(is_mean ? "mean" : "sum", dim, xs);
  const int64_t outer = detail::extent_product(xs, 0, d), n = xs.d[d], inner = detail::extent_product(xs, d + 1, xs.nd);
  Shape ys;
  for (int i = 0; i < xs.nd; ++i) {
    if (i == d && !keepdim) continue;
    ys.d[ys.nd++] = i == d ? 1 : xs.d[i];
  }
  Tensor y = tape.arena().alloc(ys);  // y: (outer, inner)
  reduce_dim_forward_f32(xv.data(), outer, n, inner, is_mean, y.data());
  return tape.record(y, {x}, [x, outer, n, inner, is_mean](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(x)) reduce_dim_backward_f32(dy.data(), outer, n, inner, is_mean, dx->data());
  });
}

Var reduce_all(Tape& tape, Var x, bool is_mean) {
  const Tensor xv = detail::contiguous_value(tape, x);
  Tensor y = tape.arena().alloc(Shape{});  // y: () scalar
  y.data()[0] = reduce_all_forward_f32(xv.data(), xv.numel(), is_mean);
  const int64_t count = xv.numel();
  return tape.record(y, {x}, [x, count, is_mean](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(x)) reduce_all_backward_f32(dy.data()[0], count, is_mean, dx->data());
  });
}

}  // namespace

Var sum(Tape& tape, Var x, int dim, bool keepdim) { return reduce_dim(tape, x, dim, keepdim, false); }
Var mean(Tape& tape, Var x, int dim, bool keepdim) { return reduce_dim(tape, x, dim, keepdim, true); }
Var sum_all(Tape& tape, Var x) { return reduce_all(tape, x, false); }
Var mean_all(Tape& tape, Var x) { return reduce_all(tape, x, true); }

}  // namespace stacom
