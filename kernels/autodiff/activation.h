// kernels/autodiff/activation.h — tape ops: pointwise activations (kernels/ops/activation.h).
#pragma once

#include "kernels/ops/activation.h"
#include "kernels/tape.h"

namespace stacom {

Var activation(Tape& tape, Var x, Activation act, float slope = 0.01f);
inline Var gelu(Tape& tape, Var x) { return activation(tape, x, Activation::GeluErf); }  // exact erf form
inline Var gelu_tanh(Tape& tape, Var x) { return activation(tape, x, Activation::GeluTanh); }
inline Var silu(Tape& tape, Var x) { return activation(tape, x, Activation::Silu); }
inline Var relu(Tape& tape, Var x) { return activation(tape, x, Activation::Relu); }
inline Var leaky_relu(Tape& tape, Var x, float slope) { return activation(tape, x, Activation::LeakyRelu, slope); }
inline Var sigmoid(Tape& tape, Var x) { return activation(tape, x, Activation::Sigmoid); }
inline Var log_sigmoid(Tape& tape, Var x) { return activation(tape, x, Activation::LogSigmoid); }
// tanh: activation(tape, x, Activation::Tanh) — not named tanh so <cmath>'s stays visible.

}  // namespace stacom
