// kernels/ops/elementwise.cpp — broadcasting binary ops and unary ops (see elementwise.h).
// Memory-bound loops: plain C++ that the compiler vectorises; OpenMP over rows of the output
// (or of the reduced input in the backward), each element owned by one thread.
#include "kernels/ops/elementwise.h"

#include <omp.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace stacom {

namespace {
// Below this many elements threads cost more than they save.
constexpr int64_t kParallelMin = 1 << 15;
}  // namespace

const char* binary_op_name(BinaryOp op) {
  switch (op) {
    case BinaryOp::Add:
      return "add";
    case BinaryOp::Sub:
      return "sub";
    case BinaryOp::Mul:
      return "mul";
    case BinaryOp::Div:
      return "div";
  }
  return "?";
}

const char* unary_op_name(UnaryOp op) {
  switch (op) {
    case UnaryOp::Neg:
      return "neg";
    case UnaryOp::Scale:
      return "scale";
    case UnaryOp::AddScalar:
      return "add_scalar";
    case UnaryOp::Square:
      return "square";
    case UnaryOp::Sqrt:
      return "sqrt";
    case UnaryOp::Exp:
      return "exp";
    case UnaryOp::Log:
      return "log";
    case UnaryOp::Reciprocal:
      return "reciprocal";
    case UnaryOp::ClampMin:
      return "clamp_min";
    case UnaryOp::Abs:
      return "abs";
  }
  return "?";
}

Broadcast make_broadcast(const Shape& a, const Shape& b) {
  Broadcast bc;
  const int nd = a.nd > b.nd ? a.nd : b.nd;
  std::array<int64_t, 4> ea{1, 1, 1, 1}, eb{1, 1, 1, 1};  // padded extents
  for (int i = 0; i < a.nd; ++i) ea[4 - a.nd + i] = a.d[i];
  for (int i = 0; i < b.nd; ++i) eb[4 - b.nd + i] = b.d[i];
  for (int d = 0; d < 4; ++d) {
    if (ea[d] != eb[d] && ea[d] != 1 && eb[d] != 1)
      throw std::invalid_argument(std::string("broadcast: shapes ") + a.str() + " and " + b.str() +
                                  " are not compatible (extents must match or be 1)");
    bc.out[d] = ea[d] == 1 ? eb[d] : ea[d];
  }
  // Contiguous strides of each input in its own padded shape; 0 where it is broadcast.
  int64_t sa = 1, sb = 1;
  for (int d = 3; d >= 0; --d) {
    bc.a_stride[d] = (ea[d] == 1 && bc.out[d] != 1) ? 0 : sa;
    bc.b_stride[d] = (eb[d] == 1 && bc.out[d] != 1) ? 0 : sb;
    sa *= ea[d];
    sb *= eb[d];
  }
  bc.out_shape.nd = nd;
  for (int i = 0; i < nd; ++i) bc.out_shape.d[i] = bc.out[4 - nd + i];
  return bc;
}

namespace {

inline float apply(BinaryOp op, float a, float b) {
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
  return 0.f;
}

// One output row (the last padded dim): y[j] = a[j·sa] op b[j·sb]. Written per op so each loop
// vectorises.
template <BinaryOp OP>
void row(const float* a, int64_t sa, const float* b, int64_t sb, int64_t n, float* y) {
  if (sa == 1 && sb == 1) {
    for (int64_t j = 0; j < n; ++j) y[j] = apply(OP, a[j], b[j]);
  } else if (sa == 1 && sb == 0) {
    const float bv = b[0];
    for (int64_t j = 0; j < n; ++j) y[j] = apply(OP, a[j], bv);
  } else if (sa == 0 && sb == 1) {
    const float av = a[0];
    for (int64_t j = 0; j < n; ++j) y[j] = apply(OP, av, b[j]);
  } else {
    for (int64_t j = 0; j < n; ++j) y[j] = apply(OP, a[j * sa], b[j * sb]);
  }
}

template <BinaryOp OP>
void forward_rows(const float* a, const float* b, const Broadcast& bc, float* y) {
  const int64_t n3 = bc.out[3];
  const int64_t rows = bc.out[0] * bc.out[1] * bc.out[2];
  // y: (rows, n3); row r has padded index (r / (o1·o2), r / o2 % o1, r % o2).
#pragma omp parallel for schedule(static) if (rows * n3 >= kParallelMin)
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t i2 = r % bc.out[2], i1 = (r / bc.out[2]) % bc.out[1], i0 = r / (bc.out[2] * bc.out[1]);
    const int64_t oa = i0 * bc.a_stride[0] + i1 * bc.a_stride[1] + i2 * bc.a_stride[2];
    const int64_t ob = i0 * bc.b_stride[0] + i1 * bc.b_stride[1] + i2 * bc.b_stride[2];
    row<OP>(a + oa, bc.a_stride[3], b + ob, bc.b_stride[3], n3, y + r * n3);
  }
}

// d y / d(input) · g for one output element, in double (the reference's arithmetic).
inline double grad_term(BinaryOp op, bool wrt_a, double g, double av, double bv) {
  switch (op) {
    case BinaryOp::Add:
      return g;  // y = a + b
    case BinaryOp::Sub:
      return wrt_a ? g : -g;  // y = a − b
    case BinaryOp::Mul:
      return wrt_a ? g * bv : g * av;  // y = a·b
    case BinaryOp::Div:
      return wrt_a ? g / bv : -g * av / (bv * bv);  // y = a/b
  }
  return 0;
}

// dx += Σ over the dims x was broadcast along of grad_term(...). Every x element sums its terms in
// ascending output order (in double), exactly as the reference does, so the result is bitwise the
// reference's and independent of the thread count.
void backward_one(BinaryOp op, bool wrt_a, const float* a, const float* b, const float* dy, const Broadcast& bc,
                  float* dx) {
  const std::array<int64_t, 4>& xs = wrt_a ? bc.a_stride : bc.b_stride;
  const int64_t n3 = bc.out[3], rows = bc.out[0] * bc.out[1] * bc.out[2];
  const bool broadcast = (xs[0] == 0 && bc.out[0] > 1) || (xs[1] == 0 && bc.out[1] > 1) ||
                         (xs[2] == 0 && bc.out[2] > 1) || (xs[3] == 0 && bc.out[3] > 1);
  // Offsets of a, b and x for the first element of output row r.
  const auto row_offsets = [&](int64_t r, int64_t& oa, int64_t& ob, int64_t& ox) {
    const int64_t i2 = r % bc.out[2], i1 = (r / bc.out[2]) % bc.out[1], i0 = r / (bc.out[2] * bc.out[1]);
    oa = i0 * bc.a_stride[0] + i1 * bc.a_stride[1] + i2 * bc.a_stride[2];
    ob = i0 * bc.b_stride[0] + i1 * bc.b_stride[1] + i2 * bc.b_stride[2];
    ox = i0 * xs[0] + i1 * xs[1] + i2 * xs[2];
  };
  const int64_t sa = bc.a_stride[3], sb = bc.b_stride[3];
  if (!broadcast) {
    // x has the output's shape: one term per element, rows split across threads.
#pragma omp parallel for schedule(static) if (bc.numel() >= kParallelMin)
    for (int64_t r = 0; r < rows; ++r) {
      int64_t oa, ob, ox;
      row_offsets(r, oa, ob, ox);
      const float* g = dy + r * n3;  // g: (n3)
      for (int64_t j = 0; j < n3; ++j)
        dx[ox + j] += float(grad_term(op, wrt_a, double(g[j]), double(a[oa + j * sa]), double(b[ob + j * sb])));
    }
    return;
  }
  // x is broadcast: accumulate in double over the output rows in ascending order. When x keeps the
  // last dim, threads split its columns (each x element still owned by one thread); otherwise serial.
  const int64_t nx = (xs[3] == 0 ? 1 : n3) *
                     ((xs[0] == 0 ? 1 : bc.out[0]) * (xs[1] == 0 ? 1 : bc.out[1]) * (xs[2] == 0 ? 1 : bc.out[2]));
  std::vector<double> acc(static_cast<size_t>(nx), 0.0);  // acc: (numel of x)
  const int64_t sx = xs[3];
  const bool split_columns = sx != 0 && bc.numel() >= kParallelMin;
#pragma omp parallel if (split_columns)
  {
    int64_t j0 = 0, j1 = n3;
    if (split_columns) {
      const int64_t nt = omp_get_num_threads(), t = omp_get_thread_num();
      j0 = n3 * t / nt;
      j1 = n3 * (t + 1) / nt;
    }
    for (int64_t r = 0; r < rows; ++r) {
      int64_t oa, ob, ox;
      row_offsets(r, oa, ob, ox);
      const float* g = dy + r * n3;
      for (int64_t j = j0; j < j1; ++j)
        acc[static_cast<size_t>(ox + j * sx)] +=
            grad_term(op, wrt_a, double(g[j]), double(a[oa + j * sa]), double(b[ob + j * sb]));
    }
  }
  for (int64_t e = 0; e < nx; ++e) dx[e] += float(acc[static_cast<size_t>(e)]);
}

}  // namespace

void binary_forward_f32(BinaryOp op, const float* a, const float* b, const Broadcast& bc, float* y) {
  switch (op) {
    case BinaryOp::Add:
      forward_rows<BinaryOp::Add>(a, b, bc, y);
      break;
    case BinaryOp::Sub:
      forward_rows<BinaryOp::Sub>(a, b, bc, y);
      break;
    case BinaryOp::Mul:
      forward_rows<BinaryOp::Mul>(a, b, bc, y);
      break;
    case BinaryOp::Div:
      forward_rows<BinaryOp::Div>(a, b, bc, y);
      break;
  }
}

void binary_backward_f32(BinaryOp op, const float* a, const float* b, const float* dy, const Broadcast& bc, float* da,
                         float* db) {
  if (da) backward_one(op, true, a, b, dy, bc, da);
  if (db) backward_one(op, false, a, b, dy, bc, db);
}

namespace {
inline float unary(UnaryOp op, float p, float x) {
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
      return 1.f / x;
    case UnaryOp::ClampMin:
      return x < p ? p : x;
    case UnaryOp::Abs:
      return std::fabs(x);
  }
  return 0.f;
}
}  // namespace

void unary_forward_f32(UnaryOp op, float p, const float* x, int64_t n, float* y) {
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
  for (int64_t i = 0; i < n; ++i) y[i] = unary(op, p, x[i]);
}

void unary_backward_f32(UnaryOp op, float p, const float* x, const float* y, const float* dy, int64_t n, float* dx) {
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
  for (int64_t i = 0; i < n; ++i) {
    float d = 0.f;  // f'(x), computed as in the reference
    switch (op) {
      case UnaryOp::Neg:
        d = -1.f;
        break;  // inverts y = −x
      case UnaryOp::Scale:
        d = p;
        break;  // y = p·x
      case UnaryOp::AddScalar:
        d = 1.f;
        break;  // y = x + p
      case UnaryOp::Square:
        d = 2.f * x[i];
        break;  // y = x²
      case UnaryOp::Sqrt:
        d = 0.5f / y[i];
        break;  // y = √x
      case UnaryOp::Exp:
        d = y[i];
        break;  // y = eˣ
      case UnaryOp::Log:
        d = 1.f / x[i];
        break;  // y = ln x
      case UnaryOp::Reciprocal:
        d = -1.f / (x[i] * x[i]);
        break;  // y = 1/x
      case UnaryOp::ClampMin:
        d = x[i] >= p ? 1.f : 0.f;
        break;  // y = max(x, p)
      case UnaryOp::Abs:
        d = x[i] > 0.f ? 1.f : (x[i] < 0.f ? -1.f : 0.f);
        break;  // y = |x|
    }
    dx[i] += dy[i] * d;
  }
}

}  // namespace stacom
