// kernels/ops/reference/layer_norm_ref.h — naive layer normalisation over the last dimension
// (PyTorch nn.LayerNorm / F.layer_norm semantics), templated on the scalar type so that the gradient
// checks run it in double. The optimised float32 kernels are in kernels/ops/layer_norm.h.
//
//   y = (x − μ)·r·γ + β,   μ = mean(x),  σ² = mean((x − μ)²) (biased, as torch),  r = 1/√(σ² + ε)
//
// Two passes per row (mean, then centred variance), accumulated in T in ascending order.
#pragma once

#include <cmath>
#include <cstdint>

namespace stacom {

// x, y: (rows, d); gamma, beta: (d) or nullptr (non-affine: γ = 1, β = 0); mean, rstd: (rows) or nullptr.
template <class T>
void layer_norm_forward_ref(const T* x, int64_t rows, int64_t d, const T* gamma, const T* beta, T eps, T* y,
                            T* mean_out, T* rstd_out) {
  for (int64_t i = 0; i < rows; ++i) {
    const T* xr = x + i * d;
    T sum = 0;
    for (int64_t j = 0; j < d; ++j) sum += xr[j];
    const T mean = sum / T(d);
    T sq = 0;
    for (int64_t j = 0; j < d; ++j) sq += (xr[j] - mean) * (xr[j] - mean);
    const T rstd = T(1) / std::sqrt(sq / T(d) + eps);
    for (int64_t j = 0; j < d; ++j) {
      const T xhat = (xr[j] - mean) * rstd;
      y[i * d + j] = xhat * (gamma ? gamma[j] : T(1)) + (beta ? beta[j] : T(0));
    }
    if (mean_out) mean_out[i] = mean;
    if (rstd_out) rstd_out[i] = rstd;
  }
}

// Inverts the forward's last line y = x̂·γ + β with x̂ = (x − μ)·r:
//   g = dy·γ,  dx += r·(g − mean(g) − x̂·mean(g·x̂))
// (μ and r depend on every x of the row; the two means are their contributions). ADDS into dx.
// x, dy, dx: (rows, d); mean, rstd: (rows) as saved by the forward; gamma: (d) or nullptr.
template <class T>
void layer_norm_backward_ref(const T* x, const T* mean, const T* rstd, const T* dy, int64_t rows, int64_t d,
                             const T* gamma, T* dx) {
  for (int64_t i = 0; i < rows; ++i) {
    const T* xr = x + i * d;
    const T* dyr = dy + i * d;
    T sum_g = 0, sum_gx = 0;
    for (int64_t j = 0; j < d; ++j) {
      const T g = dyr[j] * (gamma ? gamma[j] : T(1));
      const T xhat = (xr[j] - mean[i]) * rstd[i];
      sum_g += g;
      sum_gx += g * xhat;
    }
    const T mean_g = sum_g / T(d), mean_gx = sum_gx / T(d);
    for (int64_t j = 0; j < d; ++j) {
      const T g = dyr[j] * (gamma ? gamma[j] : T(1));
      const T xhat = (xr[j] - mean[i]) * rstd[i];
      dx[i * d + j] += rstd[i] * (g - mean_g - xhat * mean_gx);
    }
  }
}

}  // namespace stacom
