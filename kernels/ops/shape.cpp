// kernels/ops/shape.cpp — strided copies, concat and index_select (see shape.h).
#include "kernels/ops/shape.h"

#include <cstring>

namespace stacom {

namespace {
constexpr int64_t kParallelMin = 1 << 15;
}  // namespace

Strided4 strided_of(const Tensor& t) {
  Strided4 w;
  const int nd = t.ndim();
  for (int i = 0; i < nd; ++i) {
    w.ext[4 - nd + i] = t.dim(i);
    w.stride[4 - nd + i] = t.stride(i);
  }
  return w;
}

void gather_strided_f32(const float* src, const Strided4& w, float* dst) {
  const int64_t rows = w.ext[0] * w.ext[1] * w.ext[2], n3 = w.ext[3];
#pragma omp parallel for schedule(static) if (rows * n3 >= kParallelMin)
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t i2 = r % w.ext[2], i1 = (r / w.ext[2]) % w.ext[1], i0 = r / (w.ext[2] * w.ext[1]);
    const float* s = src + i0 * w.stride[0] + i1 * w.stride[1] + i2 * w.stride[2];
    float* d = dst + r * n3;  // d: (n3)
    if (w.stride[3] == 1) {
      std::memcpy(d, s, static_cast<size_t>(n3) * sizeof(float));
    } else {
      for (int64_t j = 0; j < n3; ++j) d[j] = s[j * w.stride[3]];
    }
  }
}

void scatter_add_strided_f32(const float* src, const Strided4& w, float* dst) {
  // Inverts gather_strided: dst[walk(k)] += src[k]. Distinct rows never share an element, so rows
  // can go to different threads.
  const int64_t rows = w.ext[0] * w.ext[1] * w.ext[2], n3 = w.ext[3];
#pragma omp parallel for schedule(static) if (rows * n3 >= kParallelMin)
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t i2 = r % w.ext[2], i1 = (r / w.ext[2]) % w.ext[1], i0 = r / (w.ext[2] * w.ext[1]);
    float* d = dst + i0 * w.stride[0] + i1 * w.stride[1] + i2 * w.stride[2];
    const float* s = src + r * n3;  // s: (n3)
    for (int64_t j = 0; j < n3; ++j) d[j * w.stride[3]] += s[j];
  }
}

void concat_forward_f32(const float* const* inputs, const int64_t* lens, int count, int64_t outer, int64_t inner,
                        float* y) {
  int64_t total = 0;
  for (int k = 0; k < count; ++k) total += lens[k];
#pragma omp parallel for schedule(static) if (outer * total * inner >= kParallelMin)
  for (int64_t o = 0; o < outer; ++o) {
    float* row = y + o * total * inner;  // row: (total · inner)
    for (int k = 0; k < count; ++k) {
      const int64_t block = lens[k] * inner;
      std::memcpy(row, inputs[k] + o * block, static_cast<size_t>(block) * sizeof(float));
      row += block;
    }
  }
}

void concat_backward_f32(const float* dy, const int64_t* lens, int count, int64_t outer, int64_t inner,
                         float* const* dxs) {
  // Inverts the block copies of concat_forward: each input's gradient is its block of dy.
  int64_t total = 0;
  for (int k = 0; k < count; ++k) total += lens[k];
#pragma omp parallel for schedule(static) if (outer * total * inner >= kParallelMin)
  for (int64_t o = 0; o < outer; ++o) {
    const float* row = dy + o * total * inner;
    for (int k = 0; k < count; ++k) {
      const int64_t block = lens[k] * inner;
      if (dxs[k]) {
        float* d = dxs[k] + o * block;
        for (int64_t j = 0; j < block; ++j) d[j] += row[j];
      }
      row += block;
    }
  }
}

void index_select_forward_f32(const float* x, int64_t outer, int64_t n, int64_t inner, const int64_t* index, int64_t m,
                              float* y) {
#pragma omp parallel for schedule(static) if (outer * m * inner >= kParallelMin)
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t j = 0; j < m; ++j)
      std::memcpy(y + (o * m + j) * inner, x + (o * n + index[j]) * inner, static_cast<size_t>(inner) * sizeof(float));
}

void index_select_backward_f32(const float* dy, int64_t outer, int64_t n, int64_t inner, const int64_t* index,
                               int64_t m, float* dx) {
  // Inverts y[o, j] = x[o, index[j]]. Threads split `outer` only, so a repeated index is always
  // accumulated by one thread in ascending j.
#pragma omp parallel for schedule(static) if (outer > 1 && outer * m * inner >= kParallelMin)
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t j = 0; j < m; ++j) {
      float* d = dx + (o * n + index[j]) * inner;
      const float* s = dy + (o * m + j) * inner;
      for (int64_t i = 0; i < inner; ++i) d[i] += s[i];
    }
}

}  // namespace stacom
