// kernels/ops/reference/elementwise_ref.h — naive reference kernels for kernels/ops/elementwise.h,
// templated on the scalar type so gradient checks run in double. One output element at a time,
// index arithmetic spelled out, no threads.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/ops/elementwise.h"

namespace stacom::ref {

template <class T>
T binary_apply(BinaryOp op, T a, T b) {
  switch (op) {
    case BinaryOp::Add:
      return a + b;
    case BinaryOp::Sub:
      return a - b;
    case BinaryOp::Mul:
      return a * b;
    case BinaryOp::Div:
      return a / b;
  }
  return T(0);
}

// Offsets of a and b for the output element with padded index (i0, i1, i2, i3).
inline void broadcast_offsets(const Broadcast& bc, int64_t flat, int64_t& off_a, int64_t& off_b) {
  int64_t idx[4];
  for (int d = 3; d >= 0; --d) {
    idx[d] = flat % bc.out[d];
    flat /= bc.out[d];
  }
  off_a = off_b = 0;
  for (int d = 0; d < 4; ++d) {
    off_a += idx[d] * bc.a_stride[d];
    off_b += idx[d] * bc.b_stride[d];
  }
}

// y: (bc.out_shape) = a (op) b
template <class T>
void binary_forward_ref(BinaryOp op, const T* a, const T* b, const Broadcast& bc, T* y) {
  for (int64_t i = 0; i < bc.numel(); ++i) {
    int64_t oa, ob;
    broadcast_offsets(bc, i, oa, ob);
    y[i] = binary_apply(op, a[oa], b[ob]);
  }
}

// Accumulates the broadcast-reduced gradients: terms are summed per input element in ascending
// output order (in double, as the optimised kernel does), then added to da / db.
template <class T>
void binary_backward_ref(BinaryOp op, const T* a, const T* b, const T* dy, const Broadcast& bc, T* da, T* db,
                         int64_t numel_a, int64_t numel_b) {
  std::vector<double> sa(da ? numel_a : 0, 0.0), sb(db ? numel_b : 0, 0.0);
  for (int64_t i = 0; i < bc.numel(); ++i) {
    int64_t oa, ob;
    broadcast_offsets(bc, i, oa, ob);
    const double g = double(dy[i]);
    double ga = 0, gb = 0;
    switch (op) {
      case BinaryOp::Add:
        ga = g;
        gb = g;
        break;  // y = a + b
      case BinaryOp::Sub:
        ga = g;
        gb = -g;
        break;  // y = a − b
      case BinaryOp::Mul:
        ga = g * double(b[ob]);
        gb = g * double(a[oa]);
        break;               // y = a·b
      case BinaryOp::Div: {  // y = a / b
        const double bv = double(b[ob]);
        ga = g / bv;
        gb = -g * double(a[oa]) / (bv * bv);
        break;
      }
    }
    if (da) sa[static_cast<size_t>(oa)] += ga;
    if (db) sb[static_cast<size_t>(ob)] += gb;
  }
  for (int64_t i = 0; da && i < numel_a; ++i) da[i] += T(sa[static_cast<size_t>(i)]);
  for (int64_t i = 0; db && i < numel_b; ++i) db[i] += T(sb[static_cast<size_t>(i)]);
}

template <class T>
T unary_apply(UnaryOp op, T p, T x) {
  switch (op) {
    case UnaryOp::Neg:
      return -x;
    case UnaryOp::Scale:
      return p * x;
    case UnaryOp::AddScalar:
      return x + p;
    case UnaryOp::Square:
      return x * x;
    case UnaryOp::Sqrt:
      return std::sqrt(x);
    case UnaryOp::Exp:
      return std::exp(x);
    case UnaryOp::Log:
      return std::log(x);
    case UnaryOp::Reciprocal:
      return T(1) / x;
    case UnaryOp::ClampMin:
      return x < p ? p : x;
    case UnaryOp::Abs:
      return std::fabs(x);
  }
  return T(0);
}

// d f(x; p) / dx
template <class T>
T unary_derivative(UnaryOp op, T p, T x) {
  switch (op) {
    case UnaryOp::Neg:
      return T(-1);
    case UnaryOp::Scale:
      return p;
    case UnaryOp::AddScalar:
      return T(1);
    case UnaryOp::Square:
      return T(2) * x;
    case UnaryOp::Sqrt:
      return T(0.5) / std::sqrt(x);
    case UnaryOp::Exp:
      return std::exp(x);
    case UnaryOp::Log:
      return T(1) / x;
    case UnaryOp::Reciprocal:
      return T(-1) / (x * x);
    case UnaryOp::ClampMin:
      return x >= p ? T(1) : T(0);
    case UnaryOp::Abs:
      return x > T(0) ? T(1) : (x < T(0) ? T(-1) : T(0));
  }
  return T(0);
}

template <class T>
void unary_forward_ref(UnaryOp op, T p, const T* x, int64_t n, T* y) {
  for (int64_t i = 0; i < n; ++i) y[i] = unary_apply(op, p, x[i]);
}

template <class T>
void unary_backward_ref(UnaryOp op, T p, const T* x, const T* dy, int64_t n, T* dx) {
  for (int64_t i = 0; i < n; ++i) dx[i] += dy[i] * unary_derivative(op, p, x[i]);
}

}  // namespace stacom::ref
