// kernels/ops/reference/activation_ref.h — naive reference activations (kernels/ops/activation.h),
// templated on the scalar type; the math written out with <cmath> functions, one element at a time.
#pragma once

#include <cmath>
#include <cstdint>

#include "kernels/ops/activation.h"

namespace stacom::ref {

template <class T>
T sigmoid_ref(T x) {
  // Evaluated on the side where e^(−|x|) ≤ 1 so neither branch overflows.
  if (x >= T(0)) return T(1) / (T(1) + std::exp(-x));
  const T e = std::exp(x);
  return e / (T(1) + e);
}

template <class T>
T activation_ref(Activation act, T x, T slope) {
  constexpr double kSqrt1_2 = 0.70710678118654752440;
  constexpr double kSqrt2OverPi = 0.79788456080286535588;
  switch (act) {
    case Activation::GeluErf:
      return x * T(0.5) * (T(1) + std::erf(x * T(kSqrt1_2)));
    case Activation::GeluTanh: {
      const T u = T(kSqrt2OverPi) * (x + T(0.044715) * x * x * x);
      return T(0.5) * x * (T(1) + std::tanh(u));
    }
    case Activation::Silu:
      return x * sigmoid_ref(x);
    case Activation::Relu:
      return x > T(0) ? x : T(0);
    case Activation::LeakyRelu:
      return x > T(0) ? x : slope * x;
    case Activation::Sigmoid:
      return sigmoid_ref(x);
    case Activation::Tanh:
      return std::tanh(x);
    case Activation::LogSigmoid:
      return std::fmin(x, T(0)) - std::log1p(std::exp(-std::fabs(x)));
  }
  return T(0);
}

// f'(x)
template <class T>
T activation_derivative_ref(Activation act, T x, T slope) {
  constexpr double kSqrt1_2 = 0.70710678118654752440;
  constexpr double kInvSqrt2Pi = 0.39894228040143267794;  // 1/√(2π)
  constexpr double kSqrt2OverPi = 0.79788456080286535588;
  switch (act) {
    case Activation::GeluErf: {  // Φ(x) + x·φ(x)
      const T cdf = T(0.5) * (T(1) + std::erf(x * T(kSqrt1_2)));
      const T pdf = T(kInvSqrt2Pi) * std::exp(T(-0.5) * x * x);
      return cdf + x * pdf;
    }
    case Activation::GeluTanh: {  // ½(1 + tanh u) + ½x(1 − tanh²u)·u'
      const T u = T(kSqrt2OverPi) * (x + T(0.044715) * x * x * x);
      const T th = std::tanh(u);
      const T du = T(kSqrt2OverPi) * (T(1) + T(3 * 0.044715) * x * x);
      return T(0.5) * (T(1) + th) + T(0.5) * x * (T(1) - th * th) * du;
    }
    case Activation::Silu: {  // σ(x)(1 + x(1 − σ(x)))
      const T s = sigmoid_ref(x);
      return s * (T(1) + x * (T(1) - s));
    }
    case Activation::Relu:
      return x > T(0) ? T(1) : T(0);
    case Activation::LeakyRelu:
      return x > T(0) ? T(1) : slope;
    case Activation::Sigmoid: {
      const T s = sigmoid_ref(x);
      return s * (T(1) - s);
    }
    case Activation::Tanh: {
      const T t = std::tanh(x);
      return T(1) - t * t;
    }
    case Activation::LogSigmoid:
      return sigmoid_ref(-x);  // d/dx log σ(x) = 1 − σ(x) = σ(−x)
  }
  return T(0);
}

template <class T>
void activation_forward_ref(Activation act, const T* x, int64_t n, T* y, T slope = T(0.01)) {
  for (int64_t i = 0; i < n; ++i) y[i] = activation_ref(act, x[i], slope);
}

template <class T>
void activation_backward_ref(Activation act, const T* x, const T* dy, int64_t n, T* dx, T slope = T(0.01)) {
  for (int64_t i = 0; i < n; ++i) dx[i] += dy[i] * activation_derivative_ref(act, x[i], slope);
}

}  // namespace stacom::ref
