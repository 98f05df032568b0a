// tests/body/test_rotations.cpp — rotation conversions: known values, round trips, every backward against
// central differences in double (including each branch: argmax candidates, small angles), tape ops against the
// templates, and 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <vector>

#include "engine/body/rotations.h"
#include "tests/gradient_check.h"
#include "tests/test_support.h"

using namespace stacom;
using namespace stacom::body;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Central differences of g·f(x) against the analytic backward; returns max |analytic − numeric| / max(1, max|numeric|).
template <int In, int Out>
double grad_check(const std::function<void(const double*, double*)>& f,
                  const std::function<void(const double*, const double*, double*)>& b, const double* x0,
                  uint64_t seed) {
  const std::vector<double> g = test::random_doubles(Out, seed);
  double analytic[In] = {};
  b(x0, g.data(), analytic);
  std::vector<double> x(x0, x0 + In);
  const auto loss = [&] {
    double y[Out];
    f(x.data(), y);
    double s = 0;
    for (int o = 0; o < Out; ++o) s += g[o] * y[o];
    return s;
  };
  const std::vector<double> numeric = test::numeric_gradient(x, loss, 1e-6);
  const test::DiffReport r = test::compare(analytic, numeric.data(), In);
  return r.max_abs_diff / std::max(1.0, r.max_abs_ref);
}

void random_rotation(uint64_t seed, double max_angle, double* R, double* aa_out = nullptr) {
  const std::vector<double> v = test::random_doubles(4, seed);
  double axis[3] = {v[0], v[1], v[2]};
  const double n = std::sqrt(dot3(axis, axis));
  const double angle = (0.5 * (v[3] + 1)) * max_angle;
  double aa[3] = {axis[0] / n * angle, axis[1] / n * angle, axis[2] / n * angle};
  axis_angle_to_matrix(aa, R);
  if (aa_out) std::memcpy(aa_out, aa, sizeof(aa));
}

}  // namespace

TEST_CASE("rotations: known values") {
  // 90° about Z maps X to Y: R = [[0, −1, 0], [1, 0, 0], [0, 0, 1]] (row-major).
  const double aa[3] = {0, 0, kPi / 2};
  double R[9];
  axis_angle_to_matrix(aa, R);
  const double want[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  for (int i = 0; i < 9; ++i) CHECK(R[i] == doctest::Approx(want[i]).epsilon(1e-7));
  // Zero vector: batch_rodrigues gives exactly the identity (the +1e-8 keeps the division finite).
  const float zero[3] = {0, 0, 0};
  float I[9];
  axis_angle_to_matrix(zero, I);
  for (int i = 0; i < 9; ++i) CHECK(I[i] == (i % 4 == 0 ? 1.0f : 0.0f));
  // 180° about X: the argmax picks candidate 1 → q = (0, 1, 0, 0) and axis-angle (π, 0, 0).
  const double Rx[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};
  double q[4], a[3];
  matrix_to_quaternion(Rx, q);
  CHECK(q[0] == doctest::Approx(0.0));
  CHECK(q[1] == doctest::Approx(1.0));
  matrix_to_axis_angle(Rx, a);
  CHECK(a[0] == doctest::Approx(kPi));
  CHECK(std::fabs(a[1]) < 1e-12);
  // 6D of a matrix is its first two rows.
  double d6[6];
  matrix_to_rot6d(want, d6);
  for (int i = 0; i < 6; ++i) CHECK(d6[i] == want[i]);
}

TEST_CASE("rotations: round trips") {
  for (uint64_t s = 0; s < 50; ++s) {
    // An exactly orthonormal rotation from a unit quaternion (batch_rodrigues' +1e-8 leaves its output
    // orthonormal only to about 1e-8).
    std::vector<double> q0 = test::random_doubles(4, 100 + s);
    const double qn = std::sqrt(q0[0] * q0[0] + q0[1] * q0[1] + q0[2] * q0[2] + q0[3] * q0[3]);
    for (double& x : q0) x /= qn;
    double R[9];
    quaternion_to_matrix(q0.data(), R);
    // matrix → 6D → matrix.
    double d6[6], R2[9];
    matrix_to_rot6d(R, d6);
    rot6d_to_matrix(d6, R2);
    CHECK(test::compare(R2, R, 9).max_abs_diff < 1e-12);
    // matrix → quaternion → matrix; the quaternion is ±q0 (no sign standardisation).
    double q[4], R3[9];
    matrix_to_quaternion(R, q);
    const double sgn = q[0] * q0[0] + q[1] * q0[1] + q[2] * q0[2] + q[3] * q0[3] > 0 ? 1 : -1;
    for (int k = 0; k < 4; ++k) CHECK(std::fabs(q[k] - sgn * q0[k]) < 1e-12);
    quaternion_to_matrix(q, R3);
    CHECK(test::compare(R3, R, 9).max_abs_diff < 1e-12);
    // axis-angle → matrix → axis-angle: the same rotation always; the same vector when the angle is below π/2
    // (then candidate 0, w > 0, is chosen; above it the release's conversion may return the 2π − θ twin).
    double aa[3], Ra[9], aa2[3], Rb[9];
    random_rotation(300 + s, 3.0, Ra, aa);
    matrix_to_axis_angle(Ra, aa2);
    axis_angle_to_matrix(aa2, Rb);
    CHECK(test::compare(Rb, Ra, 9).max_abs_diff < 1e-7);  // both carry batch_rodrigues' 1e-8 perturbation
    if (std::sqrt(dot3(aa, aa)) < kPi / 2) CHECK(test::compare(aa2, aa, 3).max_abs_diff < 1e-7);
  }
  // 6D of a non-orthonormal input gives an orthonormal matrix with det +1.
  const std::vector<double> raw = test::random_doubles(6, 7);
  double R[9];
  rot6d_to_matrix(raw.data(), R);
  double c[3];
  cross3(R, R + 3, c);
  CHECK(dot3(c, R + 6) == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(std::fabs(dot3(R, R + 3)) < 1e-12);
}

TEST_CASE("rotations: backward against central differences (double)") {
  const double tol = 1e-6;
  for (uint64_t s = 0; s < 20; ++s) {
    const std::vector<double> x6 = test::random_doubles(6, 200 + s);
    CHECK(grad_check<6, 9>([](const double* x, double* y) { rot6d_to_matrix(x, y); },
                           [](const double* x, const double* g, double* d) { rot6d_to_matrix_backward(x, g, d); },
                           x6.data(), s) < tol);
    const std::vector<double> x3 = test::random_doubles(3, 300 + s, -2, 2);
    CHECK(grad_check<3, 9>([](const double* x, double* y) { axis_angle_to_matrix(x, y); },
                           [](const double* x, const double* g, double* d) { axis_angle_to_matrix_backward(x, g, d); },
                           x3.data(), s) < tol);
    const std::vector<double> x4 = test::random_doubles(4, 400 + s);
    CHECK(grad_check<4, 9>([](const double* x, double* y) { quaternion_to_matrix(x, y); },
                           [](const double* x, const double* g, double* d) { quaternion_to_matrix_backward(x, g, d); },
                           x4.data(), s) < tol);
    CHECK(grad_check<4, 3>(
              [](const double* x, double* y) { quaternion_to_axis_angle(x, y); },
              [](const double* x, const double* g, double* d) { quaternion_to_axis_angle_backward(x, g, d); },
              x4.data(), s) < tol);
    const std::vector<double> x9 = test::random_doubles(9, 450 + s);
    CHECK(grad_check<9, 6>([](const double* x, double* y) { matrix_to_rot6d(x, y); },
                           [](const double*, const double* g, double* d) { matrix_to_rot6d_backward(g, d); }, x9.data(),
                           s) < tol);
  }
  // matrix → quaternion / axis-angle: rotations whose largest candidate is each of the four, plus a perturbed
  // (non-orthonormal) one, so every branch's backward is checked.
  const double axes[4][3] = {{0.3, -0.2, 0.1}, {2.9, 0.3, 0.2}, {0.2, -2.9, 0.4}, {-0.3, 0.1, 3.0}};
  for (int c = 0; c < 4; ++c) {
    double R[9];
    axis_angle_to_matrix(axes[c], R);
    double qabs[4], args[4];
    CHECK(matrix_to_quaternion_choice(R, qabs, args) == c);
    const std::vector<double> noise = test::random_doubles(9, 500 + c, -0.01, 0.01);
    for (int i = 0; i < 9; ++i) R[i] += noise[i];
    CHECK(grad_check<9, 4>([](const double* x, double* y) { matrix_to_quaternion(x, y); },
                           [](const double* x, const double* g, double* d) { matrix_to_quaternion_backward(x, g, d); },
                           R, 600 + c) < tol);
    CHECK(grad_check<9, 3>([](const double* x, double* y) { matrix_to_axis_angle(x, y); },
                           [](const double* x, const double* g, double* d) { matrix_to_axis_angle_backward(x, g, d); },
                           R, 700 + c) < tol);
  }
  // Small-angle series branch of quaternion → axis-angle (|θ| < 1e-6): x ± h must stay in the branch.
  const double qs[4] = {1.0, 1e-8, -2e-8, 3e-8};
  CHECK(
      grad_check<4, 3>([](const double* x, double* y) { quaternion_to_axis_angle(x, y); },
                       [](const double* x, const double* g, double* d) { quaternion_to_axis_angle_backward(x, g, d); },
                       qs, 9) < 1e-4);
}

TEST_CASE("rotations: tape ops equal the templates, 1 vs 2 threads bit for bit") {
  const Tensor d6 = test::random_tensor({5, 7, 6}, 11);  // d6: (5, 7, 6)
  auto run = [&](int threads, Tensor& R_out, Tensor& grad_out) {
    omp_set_num_threads(threads);
    Tape tape;
    Var x = tape.input(d6, true);
    Var R = rot6d_to_matrix(tape, x);
    Var aa = matrix_to_axis_angle(tape, R);
    Var R2 = axis_angle_to_matrix(tape, aa);
    const Tensor dy = test::random_tensor({5, 7, 9}, 12);
    tape.backward(R2, &dy);
    R_out = tape.value(R2).clone();
    grad_out = tape.grad(x).clone();
  };
  Tensor R1, g1, R2, g2;
  run(1, R1, g1);
  run(2, R2, g2);
  CHECK(std::memcmp(R1.data(), R2.data(), sizeof(float) * R1.numel()) == 0);
  CHECK(std::memcmp(g1.data(), g2.data(), sizeof(float) * g1.numel()) == 0);
  // Row 3 against the float templates chained by hand.
  const float* x = d6.data() + 3 * 6;
  float Rm[9], aa[3], Rr[9];
  rot6d_to_matrix(x, Rm);
  matrix_to_axis_angle(Rm, aa);
  axis_angle_to_matrix(aa, Rr);
  for (int i = 0; i < 9; ++i) CHECK(R1.data()[3 * 9 + i] == Rr[i]);
  // And the gradient against the double chain.
  const Tensor dy = test::random_tensor({5, 7, 9}, 12);
  double xd[6], Rd[9], aad[3];
  for (int i = 0; i < 6; ++i) xd[i] = x[i];
  rot6d_to_matrix(xd, Rd);
  matrix_to_axis_angle(Rd, aad);
  double gR2[9], gaa[3] = {}, gR[9] = {}, gx[6] = {};
  for (int i = 0; i < 9; ++i) gR2[i] = dy.data()[3 * 9 + i];
  axis_angle_to_matrix_backward(aad, gR2, gaa);
  matrix_to_axis_angle_backward(Rd, gaa, gR);
  rot6d_to_matrix_backward(xd, gR, gx);
  const test::DiffReport r = test::compare(g1.data() + 3 * 6, std::vector<float>(gx, gx + 6).data(), 6);
  CHECK_MESSAGE(r.relative() < 1e-4, r.str());
  // Shape errors are reported, not crashed on.
  Tape tape;
  Var bad = tape.input(test::random_tensor({4, 5}, 1), false);
  CHECK_THROWS_AS(rot6d_to_matrix(tape, bad), std::invalid_argument);
}
