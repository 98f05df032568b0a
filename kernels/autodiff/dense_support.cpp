// kernels/autodiff/dense_support.cpp — see dense_support.h.
#include "kernels/autodiff/dense_support.h"

#include <stdexcept>

#include "kernels/ops/shape.h"

namespace stacom::detail {

Tensor contiguous_in_arena(Tape& tape, const Tensor& t) {
  if (t.is_contiguous()) return t;
  Tensor out = tape.arena().alloc(t.shape());
  gather_strided_f32(t.data(), strided_of(t), out.data());
  return out;
}

Tensor contiguous_value(Tape& tape, Var v) { return contiguous_in_arena(tape, tape.value(v)); }

int normalize_dim(const char* op, int dim, const Shape& shape) {
  const int d = dim < 0 ? dim + shape.nd : dim;
  if (d < 0 || d >= shape.nd)
    throw std::invalid_argument(std::string(op) + ": dim " + std::to_string(dim) + " out of range for shape " +
                                shape.str());
  return d;
}

int64_t extent_product(const Shape& s, int begin, int end) {
  int64_t p = 1;
  for (int i = begin; i < end; ++i) p *= s.d[i];
  return p;
}

}  // namespace stacom::detail
