// kernels/autodiff/layer_norm.cpp — the layer-norm tape op (see layer_norm.h).
#include "kernels/autodiff/layer_norm.h"

#include <stdexcept>
#include <string>

#include "kernels/ops/layer_norm.h"

namespace stacom {

Var layer_norm(Tape& tape, Var x, const Tensor& gamma, const Tensor& beta, float eps) {
  const Tensor xv = tape.value(x).contiguous();  // x: (rows, d) viewed from any rank ≥ 1
  if (xv.ndim() < 1) throw std::invalid_argument("layer_norm: x must have at least one dimension");
  const int64_t d = xv.dim(-1), rows = d > 0 ? xv.numel() / d : 0;
  for (const Tensor* t : {&gamma, &beta})
    if (!t->empty() && (t->shape() != Shape{d} || !t->is_contiguous()))
      throw std::invalid_argument("layer_norm: gamma/beta: expected contiguous (" + std::to_string(d) + "), got " +
                                  t->shape().str());
  Tensor y = tape.arena().alloc(xv.shape());
  const bool keep = tape.needs_grad(x);
  // stats: (rows) mean and rstd — only when a backward can follow.
  auto* stats =
      keep ? static_cast<LayerNormRowStats*>(tape.arena().alloc_bytes(size_t(rows) * sizeof(LayerNormRowStats)))
           : nullptr;
  layer_norm_forward_f32(xv.data(), rows, d, gamma.empty() ? nullptr : gamma.data(),
                         beta.empty() ? nullptr : beta.data(), eps, y.data(), stats);
  return tape.record(y, {x}, [x, xv, gamma, stats, rows, d](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(x))
      layer_norm_backward_f32(xv.data(), stats, dy.data(), rows, d, gamma.empty() ? nullptr : gamma.data(), dx->data());
  });
}

}  // namespace stacom
