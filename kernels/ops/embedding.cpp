// kernels/ops/embedding.cpp — sinusoidal embeddings (see embedding.h).
#include "kernels/ops/embedding.h"

#include <cmath>
#include <vector>

namespace stacom {

void positional_encoding_f32(int64_t max_len, int64_t d, float* pe) {
  // torch: div_term = exp(arange(0, d, 2).float() * (−ln 10000 / d)); the scalar enters as float32.
  const float c = float(-std::log(10000.0) / double(d));
  std::vector<float> div(static_cast<size_t>(d / 2));  // div: (d/2)
  for (int64_t i = 0; i < d / 2; ++i) div[static_cast<size_t>(i)] = float(std::exp(double(float(2 * i) * c)));
#pragma omp parallel for schedule(static) if (max_len * d >= (1 << 16))
  for (int64_t pos = 0; pos < max_len; ++pos)
    for (int64_t i = 0; i < d / 2; ++i) {
      const float arg = float(pos) * div[static_cast<size_t>(i)];  // position · div_term, float32
      pe[pos * d + 2 * i] = float(std::sin(double(arg)));
      pe[pos * d + 2 * i + 1] = float(std::cos(double(arg)));
    }
}

void timestep_frequencies_f32(int64_t dim, float* freq) {
  // torch: exp(arange(half) * −(ln 10000 / (half − 1))), the int arange promoted to float32.
  const int64_t half = dim / 2;
  const float c = float(-(std::log(10000.0) / double(half - 1)));
  for (int64_t i = 0; i < half; ++i) freq[i] = float(std::exp(double(float(i) * c)));
}

void timestep_embedding_forward_f32(const float* t, int64_t n, int64_t dim, float* y) {
  const int64_t half = dim / 2;
  std::vector<float> f(static_cast<size_t>(half));  // f: (half)
  timestep_frequencies_f32(dim, f.data());
  for (int64_t r = 0; r < n; ++r)
    for (int64_t i = 0; i < half; ++i) {
      const float arg = t[r] * f[static_cast<size_t>(i)];  // x[:, None] * emb[None, :], float32
      y[r * dim + i] = float(std::sin(double(arg)));
      y[r * dim + half + i] = float(std::cos(double(arg)));
    }
}

void timestep_embedding_backward_f32(const float* t, const float* dy, int64_t n, int64_t dim, float* dt) {
  const int64_t half = dim / 2;
  std::vector<float> f(static_cast<size_t>(half));
  timestep_frequencies_f32(dim, f.data());
  for (int64_t r = 0; r < n; ++r) {
    // Inverts e = [sin(t·f), cos(t·f)]: d/dt sin(t f) = f cos(t f), d/dt cos(t f) = −f sin(t f).
    double acc = 0;
    for (int64_t i = 0; i < half; ++i) {
      const double fi = f[static_cast<size_t>(i)], arg = double(t[r] * f[static_cast<size_t>(i)]);
      acc += fi * (double(dy[r * dim + i]) * std::cos(arg) - double(dy[r * dim + half + i]) * std::sin(arg));
    }
    dt[r] += float(acc);
  }
}

}  // namespace stacom
