// kernels/ops/reference/loss_ref.h — naive MSE / L1 loss and gradients, templated on the scalar type
// (reference for kernels/ops/loss.h).
#pragma once

#include <cmath>
#include <cstdint>

#include "kernels/ops/loss.h"

namespace stacom::ref {

template <class T>
T loss_forward_ref(LossKind kind, Reduction red, const T* a, const T* b, int64_t n) {
  double acc = 0;
  for (int64_t i = 0; i < n; ++i) {
    const double d = double(a[i]) - double(b[i]);
    acc += kind == LossKind::Mse ? d * d : std::fabs(d);
  }
  return T(red == Reduction::Mean ? acc / double(n) : acc);
}

template <class T>
void loss_backward_ref(LossKind kind, Reduction red, const T* a, const T* b, int64_t n, T g, T* da, T* db) {
  const T scale = red == Reduction::Mean ? g / T(n) : g;
  for (int64_t i = 0; i < n; ++i) {
    const T d = a[i] - b[i];
    const T dl = kind == LossKind::Mse ? T(2) * d : (d > T(0) ? T(1) : (d < T(0) ? T(-1) : T(0)));
    if (da) da[i] += dl * scale;
    if (db) db[i] -= dl * scale;
  }
}

}  // namespace stacom::ref
