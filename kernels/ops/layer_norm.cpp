// kernels/ops/layer_norm.cpp — layer norm dispatch over rows and the portable (baseline x86-64) row
// kernels. The AVX-512 and AVX2 row kernels are in layer_norm_avx512.cpp and layer_norm_avx2.cpp.
#include "kernels/ops/layer_norm.h"

#include <cmath>
#include <stdexcept>

#include "kernels/cpu.h"

namespace stacom {

namespace {

// Eight independent partial sums: the compiler vectorises the lanes without reassociating
// (no fast-math), and the final fold is in a fixed order.
constexpr int kLanes = 8;

float fold(const float (&lane)[kLanes]) {
  return ((lane[0] + lane[4]) + (lane[1] + lane[5])) + ((lane[2] + lane[6]) + (lane[3] + lane[7]));
}

using RowForward = LayerNormRowStats (*)(const float*, int64_t, const float*, const float*, float, float*);
using RowBackward = void (*)(const float*, const LayerNormRowStats&, const float*, int64_t, const float*, float*);

RowForward row_forward() {
  const Isa isa = active_isa();
  return isa >= Isa::Avx512 ? layer_norm_forward_row_avx512
         : isa >= Isa::Avx2 ? layer_norm_forward_row_avx2
                            : layer_norm_forward_row_generic;
}

RowBackward row_backward() {
  const Isa isa = active_isa();
  return isa >= Isa::Avx512 ? layer_norm_backward_row_avx512
         : isa >= Isa::Avx2 ? layer_norm_backward_row_avx2
                            : layer_norm_backward_row_generic;
}

}  // namespace

LayerNormRowStats layer_norm_forward_row_generic(const float* x, int64_t d, const float* gamma, const float* beta,
                                                 float eps, float* y) {
  // x, y: (d). Sweep 1: a first estimate m₀ of the mean.
  float lane[kLanes] = {};
  int64_t j = 0;
  for (; j + kLanes <= d; j += kLanes)
    for (int l = 0; l < kLanes; ++l) lane[l] += x[j + l];
  float sum = fold(lane);
  for (; j < d; ++j) sum += x[j];
  const float m0 = sum / float(d);
  // Sweep 2: moments about m₀; μ = m₀ + s₁/d, σ² = s₂/d − (s₁/d)².
  float lane1[kLanes] = {}, lane2[kLanes] = {};
  for (j = 0; j + kLanes <= d; j += kLanes)
    for (int l = 0; l < kLanes; ++l) {
      const float c = x[j + l] - m0;
      lane1[l] += c;
      lane2[l] += c * c;
    }
  float s1 = fold(lane1), s2 = fold(lane2);
  for (; j < d; ++j) {
    const float c = x[j] - m0;
    s1 += c;
    s2 += c * c;
  }
  const float shift = s1 / float(d);
  const float var = std::fmax(s2 / float(d) - shift * shift, 0.f);
  const float rstd = 1.f / std::sqrt(var + eps);
  // Sweep 3: the output, x̂ = ((x − m₀) − shift)·r (see the header on why not x − μ).
  for (j = 0; j < d; ++j) {
    const float xhat = ((x[j] - m0) - shift) * rstd;
    y[j] = gamma ? xhat * gamma[j] + (beta ? beta[j] : 0.f) : xhat + (beta ? beta[j] : 0.f);
  }
  return {m0, shift, rstd};
}

void layer_norm_backward_row_generic(const float* x, const LayerNormRowStats& st, const float* dy, int64_t d,
                                     const float* gamma, float* dx) {
  // x, dy, dx: (d). Sweep 1: Σg and Σg·x̂ with g = dy·γ.
  float lane_g[kLanes] = {}, lane_gx[kLanes] = {};
  int64_t j = 0;
  for (; j + kLanes <= d; j += kLanes)
    for (int l = 0; l < kLanes; ++l) {
      const float g = gamma ? dy[j + l] * gamma[j + l] : dy[j + l];
      lane_g[l] += g;
      lane_gx[l] += g * (((x[j + l] - st.mean_hi) - st.mean_lo) * st.rstd);
    }
  float sum_g = fold(lane_g), sum_gx = fold(lane_gx);
  for (; j < d; ++j) {
    const float g = gamma ? dy[j] * gamma[j] : dy[j];
    sum_g += g;
    sum_gx += g * (((x[j] - st.mean_hi) - st.mean_lo) * st.rstd);
  }
  const float mean_g = sum_g / float(d), mean_gx = sum_gx / float(d);
  // Sweep 2: dx += r·(g − mean(g) − x̂·mean(g·x̂)).
  for (j = 0; j < d; ++j) {
    const float g = gamma ? dy[j] * gamma[j] : dy[j];
    const float xhat = ((x[j] - st.mean_hi) - st.mean_lo) * st.rstd;
    dx[j] += st.rstd * ((g - mean_g) - xhat * mean_gx);
  }
}

const char* layer_norm_variant() {
  const Isa isa = active_isa();
  return isa >= Isa::Avx512 ? "avx512" : isa >= Isa::Avx2 ? "avx2" : "generic";
}

void layer_norm_forward_f32(const float* x, int64_t rows, int64_t d, const float* gamma, const float* beta, float eps,
                            float* y, LayerNormRowStats* stats) {
  if (rows < 0 || d <= 0) throw std::invalid_argument("layer_norm_forward_f32: need rows >= 0 and d > 0");
  if (!(eps >= 0.f)) throw std::invalid_argument("layer_norm_forward_f32: eps must be >= 0");
  const RowForward forward = row_forward();
  // One row per iteration, one thread per row: the thread count cannot change a result.
#pragma omp parallel for schedule(static) if (rows * d >= 32768)
  for (int64_t i = 0; i < rows; ++i) {
    const LayerNormRowStats st = forward(x + i * d, d, gamma, beta, eps, y + i * d);
    if (stats) stats[i] = st;
  }
}

void layer_norm_modulated_forward_f32(const float* x, int64_t rows, int64_t d, float eps, const float* gamma,
                                      const float* beta, int64_t mod_stride, int64_t period, float* y) {
  if (rows < 0 || d <= 0 || period <= 0 || mod_stride < 0)
    throw std::invalid_argument("layer_norm_modulated_forward_f32: need rows >= 0, d > 0, period > 0, mod_stride >= 0");
  if (!(eps >= 0.f)) throw std::invalid_argument("layer_norm_modulated_forward_f32: eps must be >= 0");
  if (!gamma || !beta) throw std::invalid_argument("layer_norm_modulated_forward_f32: gamma and beta are required");
  const RowForward forward = row_forward();
  // Each row first asks for the row two ahead (its x, γ and β), so that it arrives while this one is
  // normalised: in the velocity network the modulation table was written long before and x was
  // pushed out of L2 by the weights of the GEMM that produced it (figures: benchmarks/README.md).
  const auto prefetch = [&](const float* p) {
    for (int64_t j = 0; j < d; j += 16) __builtin_prefetch(p + j);
  };
#pragma omp parallel for schedule(static) if (rows * d >= 32768)
  for (int64_t i = 0; i < rows; ++i) {
    const int64_t t = i % period, next = (i + 2) % period;
    if (i + 2 < rows) {
      prefetch(x + (i + 2) * d);
      prefetch(gamma + next * mod_stride);
      prefetch(beta + next * mod_stride);
    }
    forward(x + i * d, d, gamma + t * mod_stride, beta + t * mod_stride, eps, y + i * d);
  }
}

void layer_norm_backward_f32(const float* x, const LayerNormRowStats* stats, const float* dy, int64_t rows, int64_t d,
                             const float* gamma, float* dx) {
  if (rows < 0 || d <= 0) throw std::invalid_argument("layer_norm_backward_f32: need rows >= 0 and d > 0");
  const RowBackward backward = row_backward();
#pragma omp parallel for schedule(static) if (rows * d >= 32768)
  for (int64_t i = 0; i < rows; ++i) backward(x + i * d, stats[i], dy + i * d, d, gamma, dx + i * d);
}

}  // namespace stacom
