// kernels/autodiff/matmul.cpp — tape wrapper of kernels/ops/matmul.h.
#include "kernels/autodiff/matmul.h"

#include <stdexcept>
#include <string>

#include "kernels/autodiff/dense_support.h"
#include "kernels/ops/matmul.h"

namespace stacom {

Var matmul(Tape& tape, Var a, Var b, bool transpose_a, bool transpose_b) {
  const Shape as = tape.value(a).shape(), bs = tape.value(b).shape();
  if (as.nd < 2 || bs.nd < 2)
    throw std::invalid_argument("matmul: inputs must be at least 2-D, got " + as.str() + " and " + bs.str());
  BmmShape s;
  s.ta = transpose_a ? Trans::Yes : Trans::No;
  s.tb = transpose_b ? Trans::Yes : Trans::No;
  s.M = transpose_a ? as.d[as.nd - 1] : as.d[as.nd - 2];
  s.K = transpose_a ? as.d[as.nd - 2] : as.d[as.nd - 1];
  const int64_t kb = transpose_b ? bs.d[bs.nd - 1] : bs.d[bs.nd - 2];
  s.N = transpose_b ? bs.d[bs.nd - 2] : bs.d[bs.nd - 1];
  if (kb != s.K)
    throw std::invalid_argument("matmul: inner dimensions differ: " + as.str() + (transpose_a ? "ᵀ" : "") + " · " +
                                bs.str() + (transpose_b ? "ᵀ" : ""));
  s.batch = detail::extent_product(as, 0, as.nd - 2);
  const bool shared_b = bs.nd == 2;
  if (!shared_b) {
    bool same = bs.nd == as.nd;
    for (int i = 0; same && i < as.nd - 2; ++i) same = as.d[i] == bs.d[i];
    if (!same)
      throw std::invalid_argument("matmul: batch dims of " + as.str() + " and " + bs.str() +
                                  " differ (b must match or be 2-D)");
  }
  s.stride_a = s.M * s.K;
  s.stride_b = shared_b ? 0 : s.K * s.N;
  const Tensor av = detail::contiguous_value(tape, a), bv = detail::contiguous_value(tape, b);
  Shape cs = as;
  cs.d[cs.nd - 2] = s.M;
  cs.d[cs.nd - 1] = s.N;
  Tensor c = tape.arena().alloc(cs);  // c: (batch, M, N)
  bmm_forward_f32(s, av.data(), bv.data(), c.data());
  return tape.record(c, {a, b}, [a, b, s, av, bv](Tape& t, const Tensor& dc) {
    Tensor* da = t.grad_for(a);
    Tensor* db = t.grad_for(b);
    bmm_backward_f32(s, av.data(), bv.data(), dc.data(), da ? da->data() : nullptr, db ? db->data() : nullptr);
  });
}

}  // namespace stacom
