// kernels/ops/activation.cpp — pointwise activations (see activation.h): the scalar loops (every
// activation; the Isa::Generic path) and the dispatch to the AVX-512 / AVX2 kernels of GELU (erf),
// SiLU and sigmoid, in fixed chunks spread over OpenMP threads.
#include "kernels/ops/activation.h"

#include <cmath>

namespace stacom {

namespace {
// Fixed chunking (independent of the thread count): every element is computed by the same code
// path whichever thread runs its chunk, so results do not depend on OMP_NUM_THREADS.
constexpr int64_t kChunk = 8192;  // a multiple of every vector width used
constexpr float kSqrt1_2 = 0.70710678118654752440f;
constexpr float kInvSqrt2Pi = 0.39894228040143267794f;  // 1/√(2π)
constexpr float kSqrt2OverPi = 0.79788456080286535588f;

inline float sigmoid(float x) {
  if (x >= 0.f) return 1.f / (1.f + std::exp(-x));
  const float e = std::exp(x);
  return e / (1.f + e);
}

inline float forward_one(Activation act, float x, float slope) {
  switch (act) {
    case Activation::GeluErf:
      return x * 0.5f * (1.f + std::erf(x * kSqrt1_2));
    case Activation::GeluTanh: {
      const float u = kSqrt2OverPi * (x + 0.044715f * x * x * x);
      return 0.5f * x * (1.f + std::tanh(u));
    }
    case Activation::Silu:
      return x * sigmoid(x);
    case Activation::Relu:
      return x > 0.f ? x : 0.f;
    case Activation::LeakyRelu:
      return x > 0.f ? x : slope * x;
    case Activation::Sigmoid:
      return sigmoid(x);
    case Activation::Tanh:
      return std::tanh(x);
    case Activation::LogSigmoid:
      return std::fmin(x, 0.f) - std::log1p(std::exp(-std::fabs(x)));
  }
  return 0.f;
}

// f'(x); y = f(x) from the forward where that is cheaper.
inline float derivative_one(Activation act, float x, float y, float slope) {
  switch (act) {
    case Activation::GeluErf: {  // inverts y = x·Φ(x): Φ(x) + x·φ(x)
      const float cdf = 0.5f * (1.f + std::erf(x * kSqrt1_2));
      return cdf + x * (kInvSqrt2Pi * std::exp(-0.5f * x * x));
    }
    case Activation::GeluTanh: {  // inverts y = ½x(1 + tanh u), u = √(2/π)(x + 0.044715x³)
      const float u = kSqrt2OverPi * (x + 0.044715f * x * x * x);
      const float th = std::tanh(u);
      const float du = kSqrt2OverPi * (1.f + 3.f * 0.044715f * x * x);
      return 0.5f * (1.f + th) + 0.5f * x * (1.f - th * th) * du;
    }
    case Activation::Silu: {  // inverts y = x·σ(x)
      const float s = sigmoid(x);
      return s * (1.f + x * (1.f - s));
    }
    case Activation::Relu:
      return x > 0.f ? 1.f : 0.f;
    case Activation::LeakyRelu:
      return x > 0.f ? 1.f : slope;
    case Activation::Sigmoid:
      return y * (1.f - y);  // inverts y = σ(x)
    case Activation::Tanh:
      return 1.f - y * y;  // inverts y = tanh x
    case Activation::LogSigmoid:
      return sigmoid(-x);  // inverts y = log σ(x)
  }
  return 0.f;
}

}  // namespace

const char* activation_name(Activation a) {
  switch (a) {
    case Activation::GeluErf:
      return "gelu_erf";
    case Activation::GeluTanh:
      return "gelu_tanh";
    case Activation::Silu:
      return "silu";
    case Activation::Relu:
      return "relu";
    case Activation::LeakyRelu:
      return "leaky_relu";
    case Activation::Sigmoid:
      return "sigmoid";
    case Activation::Tanh:
      return "tanh";
    case Activation::LogSigmoid:
      return "log_sigmoid";
  }
  return "?";
}

bool activation_has_vector_kernel(Activation act) {
  return act == Activation::GeluErf || act == Activation::Silu || act == Activation::Sigmoid;
}

void activation_forward_f32(Isa isa, Activation act, const float* x, int64_t n, float* y, float slope) {
  if (!isa_supported(isa) || !activation_has_vector_kernel(act)) isa = Isa::Generic;
  const int64_t chunks = (n + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(static) if (chunks > 1)
  for (int64_t c = 0; c < chunks; ++c) {
    const int64_t b = c * kChunk, len = (n - b < kChunk) ? n - b : kChunk;
    switch (isa) {
      case Isa::Avx512:
        activation_forward_f32_avx512(act, x + b, len, y + b);
        break;
      case Isa::Avx2:
        activation_forward_f32_avx2(act, x + b, len, y + b);
        break;
      case Isa::Generic:
        for (int64_t i = b; i < b + len; ++i) y[i] = forward_one(act, x[i], slope);
        break;
    }
  }
}

void activation_backward_f32(Isa isa, Activation act, const float* x, const float* y, const float* dy, int64_t n,
                             float* dx, float slope) {
  // Sigmoid's backward needs only y (no exp): the scalar loop is already memory-bound.
  if (!isa_supported(isa) || !activation_has_vector_kernel(act) || act == Activation::Sigmoid) isa = Isa::Generic;
  const int64_t chunks = (n + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(static) if (chunks > 1)
  for (int64_t c = 0; c < chunks; ++c) {
    const int64_t b = c * kChunk, len = (n - b < kChunk) ? n - b : kChunk;
    switch (isa) {
      case Isa::Avx512:
        activation_backward_f32_avx512(act, x + b, dy + b, len, dx + b);
        break;
      case Isa::Avx2:
        activation_backward_f32_avx2(act, x + b, dy + b, len, dx + b);
        break;
      case Isa::Generic:
        for (int64_t i = b; i < b + len; ++i) dx[i] += dy[i] * derivative_one(act, x[i], y ? y[i] : 0.f, slope);
        break;
    }
  }
}

void activation_forward_f32(Activation act, const float* x, int64_t n, float* y, float slope) {
  activation_forward_f32(active_isa(), act, x, n, y, slope);
}

void activation_backward_f32(Activation act, const float* x, const float* y, const float* dy, int64_t n, float* dx,
                             float slope) {
  activation_backward_f32(active_isa(), act, x, y, dy, n, dx, slope);
}

}  // namespace stacom
