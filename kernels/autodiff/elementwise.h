// kernels/autodiff/elementwise.h — tape ops: broadcasting binary arithmetic and unary math.
#pragma once

#include "kernels/ops/elementwise.h"
#include "kernels/tape.h"

namespace stacom {

// a (op) b with torch broadcasting ((T, D) + (D), (B, T, D) · (B, 1, D), ...). Gradients for both;
// a broadcast input's gradient is summed over the broadcast dims.
Var binary(Tape& tape, BinaryOp op, Var a, Var b);
inline Var add(Tape& tape, Var a, Var b) { return binary(tape, BinaryOp::Add, a, b); }
inline Var sub(Tape& tape, Var a, Var b) { return binary(tape, BinaryOp::Sub, a, b); }
inline Var mul(Tape& tape, Var a, Var b) { return binary(tape, BinaryOp::Mul, a, b); }
inline Var div(Tape& tape, Var a, Var b) { return binary(tape, BinaryOp::Div, a, b); }

// f(x; p) elementwise (see UnaryOp). exp/log/sqrt/abs are reached through unary() so that no
// function here hides the <cmath> names inside namespace stacom.
Var unary(Tape& tape, UnaryOp op, Var x, float p = 0.f);
inline Var neg(Tape& tape, Var x) { return unary(tape, UnaryOp::Neg, x); }
inline Var scale(Tape& tape, Var x, float s) { return unary(tape, UnaryOp::Scale, x, s); }
inline Var add_scalar(Tape& tape, Var x, float s) { return unary(tape, UnaryOp::AddScalar, x, s); }
inline Var square(Tape& tape, Var x) { return unary(tape, UnaryOp::Square, x); }
inline Var reciprocal(Tape& tape, Var x) { return unary(tape, UnaryOp::Reciprocal, x); }
inline Var clamp_min(Tape& tape, Var x, float lo) { return unary(tape, UnaryOp::ClampMin, x, lo); }

}  // namespace stacom
