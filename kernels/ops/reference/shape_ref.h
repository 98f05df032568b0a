// kernels/ops/reference/shape_ref.h — naive concat, index_select and permute with explicit index
// arithmetic, templated on the scalar type (reference for kernels/ops/shape.h).
#pragma once

#include <cstdint>
#include <vector>

namespace stacom::ref {

// inputs[k]: (outer, lens[k], inner) → y: (outer, Σ lens, inner)
template <class T>
void concat_forward_ref(const std::vector<const T*>& inputs, const std::vector<int64_t>& lens, int64_t outer,
                        int64_t inner, T* y) {
  int64_t total = 0;
  for (int64_t l : lens) total += l;
  for (int64_t o = 0; o < outer; ++o) {
    int64_t offset = 0;
    for (size_t k = 0; k < inputs.size(); ++k) {
      for (int64_t j = 0; j < lens[k]; ++j)
        for (int64_t i = 0; i < inner; ++i)
          y[(o * total + offset + j) * inner + i] = inputs[k][(o * lens[k] + j) * inner + i];
      offset += lens[k];
    }
  }
}

template <class T>
void concat_backward_ref(const T* dy, const std::vector<int64_t>& lens, int64_t outer, int64_t inner,
                         const std::vector<T*>& dxs) {
  int64_t total = 0;
  for (int64_t l : lens) total += l;
  for (int64_t o = 0; o < outer; ++o) {
    int64_t offset = 0;
    for (size_t k = 0; k < dxs.size(); ++k) {
      for (int64_t j = 0; dxs[k] && j < lens[k]; ++j)
        for (int64_t i = 0; i < inner; ++i)
          dxs[k][(o * lens[k] + j) * inner + i] += dy[(o * total + offset + j) * inner + i];
      offset += lens[k];
    }
  }
}

// x: (outer, n, inner), index: (m) → y: (outer, m, inner)
template <class T>
void index_select_forward_ref(const T* x, int64_t outer, int64_t n, int64_t inner, const int64_t* index, int64_t m,
                              T* y) {
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t j = 0; j < m; ++j)
      for (int64_t i = 0; i < inner; ++i) y[(o * m + j) * inner + i] = x[(o * n + index[j]) * inner + i];
}

template <class T>
void index_select_backward_ref(const T* dy, int64_t outer, int64_t n, int64_t inner, const int64_t* index, int64_t m,
                               T* dx) {
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t j = 0; j < m; ++j)
      for (int64_t i = 0; i < inner; ++i) dx[(o * n + index[j]) * inner + i] += dy[(o * m + j) * inner + i];
}

// x: contiguous with extents dims[0..nd) → y = x.permute(order), contiguous.
template <class T>
void permute_forward_ref(const T* x, const std::vector<int64_t>& dims, const std::vector<int>& order, T* y) {
  const size_t nd = dims.size();
  std::vector<int64_t> in_stride(nd, 1), out_dims(nd);
  for (size_t d = nd; d-- > 1;) in_stride[d - 1] = in_stride[d] * dims[d];
  int64_t total = 1;
  for (size_t d = 0; d < nd; ++d) out_dims[d] = dims[static_cast<size_t>(order[d])], total *= out_dims[d];
  for (int64_t f = 0; f < total; ++f) {
    int64_t rem = f, off = 0;
    for (size_t d = nd; d-- > 0;) {
      const int64_t i = rem % out_dims[d];
      rem /= out_dims[d];
      off += i * in_stride[static_cast<size_t>(order[d])];
    }
    y[f] = x[off];
  }
}

}  // namespace stacom::ref
