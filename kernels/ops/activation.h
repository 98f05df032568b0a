// kernels/ops/activation.h — pointwise activations, forward and input-gradient backward side by side
// (float32; naive templates in reference/activation_ref.h).
//
//   GeluErf    y = x·Φ(x), Φ(x) = ½(1 + erf(x/√2))          torch F.gelu(approximate='none')
//   GeluTanh   y = ½x(1 + tanh(√(2/π)(x + 0.044715x³)))   torch F.gelu(approximate='tanh')
//   Silu       y = x·σ(x)                                   torch F.silu
//   Relu       y = max(x, 0)                                torch F.relu (gradient 0 at 0)
//   LeakyRelu  y = x > 0 ? x : slope·x                      torch F.leaky_relu(negative_slope=slope)
//   Sigmoid    y = σ(x) = 1/(1 + e⁻ˣ)                       torch.sigmoid
//   Tanh       y = tanh x                                   torch.tanh
//   LogSigmoid y = log σ(x) = min(x, 0) − log1p(e^−|x|)     torch F.logsigmoid (the discriminator score log D)
//
// GeluErf (every FFN of the velocity network), Silu (every AdaLN) and Sigmoid have AVX-512 and AVX2
// kernels (activation_avx512.cpp, activation_avx2.cpp) chosen by active_isa(): scalar libm calls cost
// 40-250 ns an element on this VM. The rest are plain scalar loops.
// Backward kernels ADD dy·f'(x) into dx.
#pragma once

#include <cstdint>

#include "kernels/cpu.h"

namespace stacom {

enum class Activation : uint8_t { GeluErf, GeluTanh, Silu, Relu, LeakyRelu, Sigmoid, Tanh, LogSigmoid };
const char* activation_name(Activation a);

// y = f(x) for n elements; `slope` is used by LeakyRelu only.
void activation_forward_f32(Activation act, const float* x, int64_t n, float* y, float slope = 0.01f);
// dx += dy·f'(x). y is the forward output (Sigmoid and Tanh use it).
void activation_backward_f32(Activation act, const float* x, const float* y, const float* dy, int64_t n, float* dx,
                             float slope = 0.01f);

// With an explicit instruction set (tests, benchmarks); the overloads above use active_isa().
// GeluErf, Silu and Sigmoid have vector kernels; the other activations run the scalar loop on any ISA.
// An ISA the CPU lacks falls back to Isa::Generic (the scalar loops over <cmath>).
void activation_forward_f32(Isa isa, Activation act, const float* x, int64_t n, float* y, float slope = 0.01f);
void activation_backward_f32(Isa isa, Activation act, const float* x, const float* y, const float* dy, int64_t n,
                             float* dx, float slope = 0.01f);
bool activation_has_vector_kernel(Activation act);

// Per-ISA vector kernels for the activations above that have one (defined in activation_avx512.cpp /
// activation_avx2.cpp; call only when the ISA is supported). Serial over one chunk: the callers thread.
void activation_forward_f32_avx512(Activation act, const float* x, int64_t n, float* y);
void activation_backward_f32_avx512(Activation act, const float* x, const float* dy, int64_t n, float* dx);
void activation_forward_f32_avx2(Activation act, const float* x, int64_t n, float* y);
void activation_backward_f32_avx2(Activation act, const float* x, const float* dy, int64_t n, float* dx);

}  // namespace stacom
