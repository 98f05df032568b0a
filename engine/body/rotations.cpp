// engine/body/rotations.cpp — the rotation tape ops: rows of (…, in) mapped to (…, out) by the float
// instantiations of the templates in rotations.h, with the matching backward recorded on the tape.
#include "engine/body/rotations.h"

#include <stdexcept>
#include <string>

namespace stacom::body {
namespace {

// Applies fwd(in_row, out_row) to every row of x: (…, In) → y: (…, Out); records
// bwd(in_row, dy_row, dx_row) which adds into dx.
template <int In, int Out, class Fwd, class Bwd>
Var map_rows(Tape& tape, Var x, const char* op_name, Fwd fwd, Bwd bwd) {
  const Tensor& xv_raw = tape.value(x);
  if (xv_raw.ndim() < 1 || xv_raw.dim(-1) != In)
    throw std::invalid_argument(std::string(op_name) + ": expected last dimension " + std::to_string(In) +
                                ", got shape " + xv_raw.shape().str());
  const Tensor xv = xv_raw.contiguous();  // x: (…, In)
  Shape out_shape = xv.shape();
  out_shape[out_shape.nd - 1] = Out;
  Tensor y = tape.arena().alloc(out_shape);  // y: (…, Out)
  const int64_t rows = xv.numel() / In;
  const float* xp = xv.data();
  float* yp = y.data();
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) fwd(xp + r * In, yp + r * Out);
  return tape.record(y, {x}, [xv, x, rows, bwd](Tape& t, const Tensor& dy) {
    Tensor* gx = t.grad_for(x);
    if (!gx) return;
    const float* xp2 = xv.data();
    const float* dyp = dy.data();
    float* gxp = gx->data();
#pragma omp parallel for schedule(static)
    for (int64_t r = 0; r < rows; ++r) bwd(xp2 + r * In, dyp + r * Out, gxp + r * In);
  });
}

}  // namespace

Var rot6d_to_matrix(Tape& tape, Var d6) {
  return map_rows<6, 9>(
      tape, d6, "rot6d_to_matrix", [](const float* in, float* out) { rot6d_to_matrix(in, out); },
      [](const float* in, const float* dy, float* dx) { rot6d_to_matrix_backward(in, dy, dx); });
}

Var matrix_to_rot6d(Tape& tape, Var R) {
  return map_rows<9, 6>(
      tape, R, "matrix_to_rot6d", [](const float* in, float* out) { matrix_to_rot6d(in, out); },
      [](const float*, const float* dy, float* dx) { matrix_to_rot6d_backward(dy, dx); });
}

Var axis_angle_to_matrix(Tape& tape, Var aa) {
  return map_rows<3, 9>(
      tape, aa, "axis_angle_to_matrix", [](const float* in, float* out) { axis_angle_to_matrix(in, out); },
      [](const float* in, const float* dy, float* dx) { axis_angle_to_matrix_backward(in, dy, dx); });
}

Var matrix_to_axis_angle(Tape& tape, Var R) {
  return map_rows<9, 3>(
      tape, R, "matrix_to_axis_angle", [](const float* in, float* out) { matrix_to_axis_angle(in, out); },
      [](const float* in, const float* dy, float* dx) { matrix_to_axis_angle_backward(in, dy, dx); });
}

Var matrix_to_quaternion(Tape& tape, Var R) {
  return map_rows<9, 4>(
      tape, R, "matrix_to_quaternion", [](const float* in, float* out) { matrix_to_quaternion(in, out); },
      [](const float* in, const float* dy, float* dx) { matrix_to_quaternion_backward(in, dy, dx); });
}

Var quaternion_to_matrix(Tape& tape, Var q) {
  return map_rows<4, 9>(
      tape, q, "quaternion_to_matrix", [](const float* in, float* out) { quaternion_to_matrix(in, out); },
      [](const float* in, const float* dy, float* dx) { quaternion_to_matrix_backward(in, dy, dx); });
}

Var quaternion_to_axis_angle(Tape& tape, Var q) {
  return map_rows<4, 3>(
      tape, q, "quaternion_to_axis_angle", [](const float* in, float* out) { quaternion_to_axis_angle(in, out); },
      [](const float* in, const float* dy, float* dx) { quaternion_to_axis_angle_backward(in, dy, dx); });
}

}  // namespace stacom::body
