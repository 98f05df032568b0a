// kernels/ops/elementwise.h — elementwise arithmetic with NumPy/PyTorch broadcasting, forward and
// input-gradient backward side by side (float32 kernels; the naive templates are in
// reference/elementwise_ref.h).
//
// Binary ops broadcast the two inputs right-aligned, as torch does: each dimension's extents are
// equal or one of them is 1, e.g. (T, D) + (D), (B, T, D) * (B, 1, D). Both inputs are padded on the
// left to 4-D; a broadcast dimension gets stride 0. The backward of a broadcast input sums the
// output gradient over the dimensions it was broadcast along. Every summed element adds its terms
// in ascending row-major order of the output index, in double, whatever the thread count.
//
// Unary ops act element by element with an optional scalar parameter (scale, add_scalar, clamp_min).
// Backward kernels ADD into dx (the tape's accumulators), nullptr outputs are skipped.
#pragma once

#include <array>
#include <cstdint>

#include "kernels/tensor.h"

namespace stacom {

enum class BinaryOp : uint8_t { Add, Sub, Mul, Div };
const char* binary_op_name(BinaryOp op);

// The broadcast of a against b: padded 4-D output extents and per-input element strides.
struct Broadcast {
  Shape out_shape;                    // the broadcast result shape (rank = max of the two ranks)
  std::array<int64_t, 4> out{};       // out_shape padded on the left with 1s
  std::array<int64_t, 4> a_stride{};  // stride of a (contiguous) per padded dim, 0 where a is broadcast
  std::array<int64_t, 4> b_stride{};
  int64_t numel() const { return out[0] * out[1] * out[2] * out[3]; }
};
// Throws std::invalid_argument naming both shapes when they do not broadcast.
Broadcast make_broadcast(const Shape& a, const Shape& b);

// y = a (op) b.  a, b contiguous with the shapes given to make_broadcast; y: (bc.out_shape).
void binary_forward_f32(BinaryOp op, const float* a, const float* b, const Broadcast& bc, float* y);
// da += reduce(dy · ∂y/∂a), db += reduce(dy · ∂y/∂b) over broadcast dims. a, b are needed by Mul/Div.
// da: (shape of a), db: (shape of b), dy: (bc.out_shape).
void binary_backward_f32(BinaryOp op, const float* a, const float* b, const float* dy, const Broadcast& bc, float* da,
                         float* db);

enum class UnaryOp : uint8_t {
  Neg,         // −x
  Scale,       // p·x
  AddScalar,   // x + p
  Square,      // x²
  Sqrt,        // √x
  Exp,         // eˣ
  Log,         // ln x
  Reciprocal,  // 1/x
  ClampMin,    // max(x, p); gradient passes where x ≥ p (torch.clamp_min's rule)
  Abs,         // |x|; gradient sign(x), 0 at 0 (torch's rule)
};
const char* unary_op_name(UnaryOp op);

// y = f(x; p) for n elements.
void unary_forward_f32(UnaryOp op, float p, const float* x, int64_t n, float* y);
// dx += dy · f'(x; p). y is the forward output (used by Sqrt, Exp, Reciprocal).
void unary_backward_f32(UnaryOp op, float p, const float* x, const float* y, const float* dy, int64_t n, float* dx);

}  // namespace stacom
