// kernels/autodiff/shape.cpp — tape wrappers of kernels/ops/shape.h.
#include "kernels/autodiff/shape.h"

#include <cstring>
#include <stdexcept>
#include <string>

#include "kernels/autodiff/dense_support.h"
#include "kernels/ops/shape.h"

namespace stacom {

namespace {
// Contiguous element strides of a shape.
std::array<int64_t, kMaxDims> contiguous_strides(const Shape& s) {
  std::array<int64_t, kMaxDims> st{};
  int64_t acc = 1;
  for (int i = s.nd - 1; i >= 0; --i) {
    st[i] = acc;
    acc *= s.d[i];
  }
  return st;
}
}  // namespace

Var concat(Tape& tape, const std::vector<Var>& inputs, int dim) {
  if (inputs.empty()) throw std::invalid_argument("concat: no inputs");
  const Shape first = tape.value(inputs[0]).shape();
  const int d = detail::normalize_dim("concat", dim, first);
  std::vector<Tensor> values;
  std::vector<int64_t> lens;
  Shape ys = first;
  ys.d[d] = 0;
  for (size_t k = 0; k < inputs.size(); ++k) {
    values.push_back(detail::contiguous_value(tape, inputs[k]));
    const Shape& s = values.back().shape();
    bool ok = s.nd == first.nd;
    for (int i = 0; ok && i < s.nd; ++i) ok = i == d || s.d[i] == first.d[i];
    if (!ok)
      throw std::invalid_argument("concat: input " + std::to_string(k) + " has shape " + s.str() +
                                  ", incompatible with " + first.str() + " along dim " + std::to_string(d));
    lens.push_back(s.d[d]);
    ys.d[d] += s.d[d];
  }
  const int64_t outer = detail::extent_product(first, 0, d), inner = detail::extent_product(first, d + 1, first.nd);
  std::vector<const float*> ptrs;
  for (const Tensor& v : values) ptrs.push_back(v.data());
  Tensor y = tape.arena().alloc(ys);  // y: (outer, Σ lens, inner)
  concat_forward_f32(ptrs.data(), lens.data(), static_cast<int>(inputs.size()), outer, inner, y.data());
  return tape.record(y, inputs, [inputs, lens, outer, inner](Tape& t, const Tensor& dy) {
    std::vector<float*> dxs;
    for (Var v : inputs) {
      Tensor* g = t.grad_for(v);
      dxs.push_back(g ? g->data() : nullptr);
    }
    concat_backward_f32(dy.data(), lens.data(), static_cast<int>(inputs.size()), outer, inner, dxs.data());
  });
}

Var slice(Tape& tape, Var x, int dim, int64_t begin, int64_t end) {
  const Tensor& xv = tape.value(x);
  const int d = detail::normalize_dim("slice", dim, xv.shape());
  if (begin < 0 || end < begin || end > xv.dim(d))
    throw std::invalid_argument("slice: [" + std::to_string(begin) + ", " + std::to_string(end) +
                                ") out of range for dim " + std::to_string(d) + " of " + xv.shape().str());
  const Tensor view = xv.slice(d, begin, end);
  // A view when it is already contiguous (e.g. a slice along the first dim), a copy otherwise.
  const Tensor y = detail::contiguous_in_arena(tape, view);
  const Shape xs = xv.shape();
  return tape.record(y, {x}, [x, xs, d, begin, end](Tape& t, const Tensor& dy) {
    Tensor* dx = t.grad_for(x);
    if (!dx) return;
    // Inverts y = x[begin:end] along d: add dy into that window of the contiguous gradient.
    Tensor window = dx->slice(d, begin, end);
    scatter_add_strided_f32(dy.data(), strided_of(window), window.data());
  });
}

Var select(Tape& tape, Var x, int dim, int64_t index) {
  const Shape xs = tape.value(x).shape();
  const int d = detail::normalize_dim("select", dim, xs);
  if (index < 0 || index >= xs.d[d])
    throw std::invalid_argument("select: index " + std::to_string(index) + " out of range for dim " +
                                std::to_string(d) + " of " + xs.str());
  Shape ys;
  for (int i = 0; i < xs.nd; ++i)
    if (i != d) ys.d[ys.nd++] = xs.d[i];
  return reshape(tape, slice(tape, x, d, index, index + 1), ys);
}

Var reshape(Tape& tape, Var x, const Shape& shape) {
  const Tensor xv = detail::contiguous_value(tape, x);
  const Tensor y = xv.reshape(shape);  // a view; throws naming both shapes if the counts differ
  const int64_t n = xv.numel();
  return tape.record(y, {x}, [x, n](Tape& t, const Tensor& dy) {
    Tensor* dx = t.grad_for(x);
    if (!dx) return;
    // Inverts the reinterpretation: the same elements in the same order.
    float* g = dx->data();
    const float* s = dy.data();
    for (int64_t i = 0; i < n; ++i) g[i] += s[i];
  });
}

Var permute(Tape& tape, Var x, const std::vector<int>& order) {
  const Tensor& xv = tape.value(x);
  const Shape xs = xv.shape();
  if (static_cast<int>(order.size()) != xs.nd)
    throw std::invalid_argument("permute: order has " + std::to_string(order.size()) + " entries for shape " +
                                xs.str());
  unsigned seen = 0;
  for (int o : order) {
    if (o < 0 || o >= xs.nd || ((seen >> o) & 1u))
      throw std::invalid_argument("permute: order is not a permutation of 0.." + std::to_string(xs.nd - 1));
    seen |= 1u << o;
  }
  // Walk the input with permuted extents/strides → contiguous output.
  Strided4 walk, grad_walk;
  const std::array<int64_t, kMaxDims> gstride = contiguous_strides(xs);
  Shape ys;
  ys.nd = xs.nd;
  for (int i = 0; i < xs.nd; ++i) {
    const int src = order[static_cast<size_t>(i)];
    ys.d[i] = xs.d[src];
    walk.ext[4 - xs.nd + i] = grad_walk.ext[4 - xs.nd + i] = xs.d[src];
    walk.stride[4 - xs.nd + i] = xv.stride(src);
    grad_walk.stride[4 - xs.nd + i] = gstride[src];
  }
  Tensor y = tape.arena().alloc(ys);  // y: (x dims in `order`)
  gather_strided_f32(xv.data(), walk, y.data());
  return tape.record(y, {x}, [x, grad_walk](Tape& t, const Tensor& dy) {
    // Inverts the permuted gather: each dy element goes back to the x position it came from.
    if (Tensor* dx = t.grad_for(x)) scatter_add_strided_f32(dy.data(), grad_walk, dx->data());
  });
}

Var transpose(Tape& tape, Var x, int dim_a, int dim_b) {
  const Shape& xs = tape.value(x).shape();
  const int a = detail::normalize_dim("transpose", dim_a, xs), b = detail::normalize_dim("transpose", dim_b, xs);
  std::vector<int> order(static_cast<size_t>(xs.nd));
  for (int i = 0; i < xs.nd; ++i) order[static_cast<size_t>(i)] = i;
  std::swap(order[static_cast<size_t>(a)], order[static_cast<size_t>(b)]);
  return permute(tape, x, order);
}

Var index_select(Tape& tape, Var x, int dim, const std::vector<int64_t>& index) {
  const Tensor xv = detail::contiguous_value(tape, x);
  const Shape& xs = xv.shape();
  const int d = detail::normalize_dim("index_select", dim, xs);
  const int64_t n = xs.d[d], m = static_cast<int64_t>(index.size());
  for (size_t j = 0; j < index.size(); ++j)
    if (index[j] < 0 || index[j] >= n)
      throw std::invalid_argument("index_select: index[" + std::to_string(j) + "] = " + std::to_string(index[j]) +
                                  " out of range [0, " + std::to_string(n) + ") for dim " + std::to_string(d) + " of " +
                                  xs.str());
  const int64_t outer = detail::extent_product(xs, 0, d), inner = detail::extent_product(xs, d + 1, xs.nd);
  Shape ys = xs;
  ys.d[d] = m;
  Tensor y = tape.arena().alloc(ys);  // y: (outer, m, inner)
  // The index list lives in the arena too, so the closure holds no heap copy.
  int64_t* idx = static_cast<int64_t*>(tape.arena().alloc_bytes(index.size() * sizeof(int64_t)));
  if (m) std::memcpy(idx, index.data(), index.size() * sizeof(int64_t));
  index_select_forward_f32(xv.data(), outer, n, inner, idx, m, y.data());
  return tape.record(y, {x}, [x, outer, n, inner, idx, m](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(x)) index_select_backward_f32(dy.data(), outer, n, inner, idx, m, dx->data());
  });
}

}  // namespace stacom
