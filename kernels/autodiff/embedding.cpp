// kernels/autodiff/embedding.cpp — see embedding.h.
#include "kernels/autodiff/embedding.h"

#include <stdexcept>
#include <string>

#include "kernels/autodiff/dense_support.h"
#include "kernels/ops/embedding.h"

namespace stacom {

Tensor positional_encoding_table(int64_t max_len, int64_t d) {
  if (max_len < 0 || d < 2 || d % 2 != 0)
    throw std::invalid_argument("positional_encoding_table: need max_len ≥ 0 and an even d ≥ 2, got " +
                                std::to_string(max_len) + ", " + std::to_string(d));
  Tensor pe({max_len, d});  // pe: (max_len, d)
  positional_encoding_f32(max_len, d, pe.data());
  return pe;
}

Var timestep_embedding(Tape& tape, Var t, int64_t dim) {
  const Tensor tv = detail::contiguous_value(tape, t);
  if (tv.ndim() > 1) throw std::invalid_argument("timestep_embedding: t must be () or (n), got " + tv.shape().str());
  if (dim < 4 || dim % 2 != 0)
    throw std::invalid_argument("timestep_embedding: dim must be even and ≥ 4, got " + std::to_string(dim));
  const int64_t n = tv.numel();
  Tensor y = tape.arena().alloc(tv.ndim() == 1 ? Shape{n, dim} : Shape{dim});  // y: (n, dim)
  timestep_embedding_forward_f32(tv.data(), n, dim, y.data());
  return tape.record(y, {t}, [t, tv, n, dim](Tape& tp, const Tensor& dy) {
    if (Tensor* dt = tp.grad_for(t)) timestep_embedding_backward_f32(tv.data(), dy.data(), n, dim, dt->data());
  });
}

}  // namespace stacom
