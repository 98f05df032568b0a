// engine/body/rotations.h — rotation representations and their derivatives: 6D ↔ matrix, axis-angle ↔
// matrix, matrix ↔ quaternion, quaternion → axis-angle.
//
// Conventions (docs/ARCHITECTURE.md §3, docs/RELEASE_NETWORKS.md §5):
//   - a rotation matrix is row-major 3×3, stored as 9 values [R00 R01 R02 R10 ... R22];
//   - 6D is the first two ROWS of the matrix [R00 R01 R02 R10 R11 R12] (pytorch3d's convention); the inverse is
//     Gram–Schmidt with F.normalize semantics (divide by max(‖x‖, 1e-12)), b3 = b1 × b2, stacked as rows;
//   - axis-angle → matrix is smplx's batch_rodrigues, including its quirk of taking the angle as
//     ‖v + 1e-8‖ (the 1e-8 is added to every component before the norm) so that a zero vector gives I;
//   - matrix → quaternion is the OLD pytorch3d matrix_to_quaternion used by the StaCOM release: four candidate
//     quaternions, the one with the largest |q_i| = sqrt(max(0, 1 ± m00 ± m11 ± m22)) is taken (first maximum on
//     ties, as torch.argmax), each candidate is divided by 2·max(|q_i|, 0.1), and NO sign standardisation
//     (w may come out negative);
//   - quaternion (w, x, y, z) → axis-angle is pytorch3d's: θ = 2·atan2(‖xyz‖, w), xyz / (sin(θ/2)/θ), with the
//     series 1/2 − θ²/48 for sin(θ/2)/θ when |θ| < 1e-6;
//   - quaternion → matrix is pytorch3d's (it divides by ‖q‖², so q need not be unit).
//
// The per-rotation functions are templates (float in the engine, double in the gradient checks). Each backward
// sits under its forward and takes the forward's inputs (it recomputes what it needs), the output gradient, and
// ADDS the input gradient into its last argument. Where the forward branches (argmax, small angle, norm below eps)
// the backward takes the same branch, exactly as torch's autograd differentiates the branch that was taken.
//
// The tape ops at the bottom apply these row by row to tensors whose last dimension is the representation's size
// (…, 6), (…, 9), (…, 3), (…, 4); leading dimensions are kept. They are OpenMP-parallel over rows (each row is
// computed by one thread, so results do not depend on the thread count).
#pragma once

#include <algorithm>
#include <cmath>

#include "kernels/tape.h"

namespace stacom::body {

// ---------------------------------------------------------------------------------------------
// Small vector helpers.
template <class T>
inline T dot3(const T* a, const T* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
template <class T>
inline void cross3(const T* a, const T* b, T* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

// F.normalize(x, eps) for a 3-vector: x / max(‖x‖, eps).
template <class T>
inline void normalize3(const T* x, T eps, T* out, T* norm_out) {
  const T n = std::sqrt(dot3(x, x));
  const T d = std::max(n, eps);
  for (int k = 0; k < 3; ++k) out[k] = x[k] / d;
  *norm_out = n;
}
// Inverts out = x / max(‖x‖, eps): with ‖x‖ > eps, dx = (g − u(u·g)) / ‖x‖ where u = out; otherwise the
// clamped denominator is a constant and dx = g / eps.
template <class T>
inline void normalize3_backward(const T* out, T norm, T eps, const T* g, T* dx) {
  if (norm > eps) {
    const T ug = dot3(out, g);
    for (int k = 0; k < 3; ++k) dx[k] += (g[k] - out[k] * ug) / norm;
  } else {
    for (int k = 0; k < 3; ++k) dx[k] += g[k] / eps;
  }
}

// ---------------------------------------------------------------------------------------------
// 6D → matrix. d6: (6) = [a1 (3), a2 (3)] → R: (9) rows b1, b2, b3.
template <class T>
inline void rot6d_to_matrix(const T* d6, T* R) {
  const T eps = T(1e-12);
  T n1, n2, u[3];
  normalize3(d6, eps, R, &n1);                              // b1 = normalize(a1)
  const T d = dot3(R, d6 + 3);                              // d = b1·a2
  for (int k = 0; k < 3; ++k) u[k] = d6[3 + k] - d * R[k];  // u = a2 − d·b1
  normalize3(u, eps, R + 3, &n2);                           // b2 = normalize(u)
  cross3(R, R + 3, R + 6);                                  // b3 = b1 × b2
}
template <class T>
inline void rot6d_to_matrix_backward(const T* d6, const T* dR, T* dd6) {
  const T eps = T(1e-12);
  T R[9], n1, n2, u[3];
  normalize3(d6, eps, R, &n1);
  const T d = dot3(R, d6 + 3);
  for (int k = 0; k < 3; ++k) u[k] = d6[3 + k] - d * R[k];
  normalize3(u, eps, R + 3, &n2);
  T gb1[3] = {dR[0], dR[1], dR[2]}, gb2[3] = {dR[3], dR[4], dR[5]}, t[3];
  // b3 = b1 × b2  →  d b1 += b2 × g3,  d b2 += g3 × b1.
  cross3(R + 3, dR + 6, t);
  for (int k = 0; k < 3; ++k) gb1[k] += t[k];
  cross3(dR + 6, R, t);
  for (int k = 0; k < 3; ++k) gb2[k] += t[k];
  // b2 = normalize(u).
  T du[3] = {0, 0, 0};
  normalize3_backward(R + 3, n2, eps, gb2, du);
  // u = a2 − d·b1  →  d a2 += du, dd = −du·b1, d b1 += −d·du.
  const T dd = -dot3(du, R);
  for (int k = 0; k < 3; ++k) {
    dd6[3 + k] += du[k] + dd * R[k];        // the second term is d = b1·a2 → d a2 += dd·b1
    gb1[k] += -d * du[k] + dd * d6[3 + k];  // d = b1·a2 → d b1 += dd·a2
  }
  // b1 = normalize(a1).
  normalize3_backward(R, n1, eps, gb1, dd6);
}

// matrix → 6D: the first two rows.
template <class T>
inline void matrix_to_rot6d(const T* R, T* d6) {
  for (int k = 0; k < 6; ++k) d6[k] = R[k];
}
template <class T>
inline void matrix_to_rot6d_backward(const T* dd6, T* dR) {
  for (int k = 0; k < 6; ++k) dR[k] += dd6[k];
}

// ---------------------------------------------------------------------------------------------
// Axis-angle → matrix (smplx batch_rodrigues). aa: (3) → R: (9).
//   angle = ‖aa + 1e-8‖, n = aa / angle, K = [n]×, R = I + sin(angle)·K + (1 − cos(angle))·K².
template <class T>
inline void skew3(const T* n, T* K) {
  K[0] = 0, K[1] = -n[2], K[2] = n[1];
  K[3] = n[2], K[4] = 0, K[5] = -n[0];
  K[6] = -n[1], K[7] = n[0], K[8] = 0;
}
template <class T>
inline void matmul3(const T* A, const T* B, T* C) {  // C = A·B (row-major 3×3)
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) C[r * 3 + c] = A[r * 3] * B[c] + A[r * 3 + 1] * B[3 + c] + A[r * 3 + 2] * B[6 + c];
}
template <class T>
inline void axis_angle_to_matrix(const T* aa, T* R) {
  const T shifted[3] = {aa[0] + T(1e-8), aa[1] + T(1e-8), aa[2] + T(1e-8)};
  const T angle = std::sqrt(dot3(shifted, shifted));
  const T n[3] = {aa[0] / angle, aa[1] / angle, aa[2] / angle};
  const T s = std::sin(angle), c = std::cos(angle);
  T K[9], K2[9];
  skew3(n, K);
  matmul3(K, K, K2);
  for (int i = 0; i < 9; ++i) R[i] = (i % 4 == 0 ? T(1) : T(0)) + s * K[i] + (T(1) - c) * K2[i];
}
template <class T>
inline void axis_angle_to_matrix_backward(const T* aa, const T* dR, T* daa) {
  const T shifted[3] = {aa[0] + T(1e-8), aa[1] + T(1e-8), aa[2] + T(1e-8)};
  const T angle = std::sqrt(dot3(shifted, shifted));
  const T n[3] = {aa[0] / angle, aa[1] / angle, aa[2] / angle};
  const T s = std::sin(angle), c = std::cos(angle);
  T K[9], K2[9];
  skew3(n, K);
  matmul3(K, K, K2);
  // R = I + s·K + (1 − c)·K²: ds = <dR, K>, dc = −<dR, K²>, dK = s·dR + (1 − c)·(dR·Kᵀ + Kᵀ·dR).
  T ds = 0, dc = 0;
  for (int i = 0; i < 9; ++i) ds += dR[i] * K[i], dc -= dR[i] * K2[i];
  T Kt[9], A[9], B[9], dK[9];
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q) Kt[r * 3 + q] = K[q * 3 + r];
  matmul3(dR, Kt, A);
  matmul3(Kt, dR, B);
  for (int i = 0; i < 9; ++i) dK[i] = s * dR[i] + (T(1) - c) * (A[i] + B[i]);
  // K = [n]× → dn.
  const T dn[3] = {dK[7] - dK[5], dK[2] - dK[6], dK[3] - dK[1]};
  // s = sin(angle), c = cos(angle).
  T dangle = ds * c - dc * s;
  // n = aa / angle → daa += dn / angle, dangle += −(dn·aa) / angle².
  dangle -= dot3(dn, aa) / (angle * angle);
  // angle = ‖aa + 1e-8‖ → daa += dangle · shifted / angle.
  for (int k = 0; k < 3; ++k) daa[k] += dn[k] / angle + dangle * shifted[k] / angle;
}

// ---------------------------------------------------------------------------------------------
// Quaternion (w, x, y, z) → matrix (pytorch3d quaternion_to_matrix; s = 2/‖q‖²).
template <class T>
inline void quaternion_to_matrix(const T* q, T* R) {
  const T r = q[0], i = q[1], j = q[2], k = q[3];
  const T s = T(2) / (r * r + i * i + j * j + k * k);
  R[0] = 1 - s * (j * j + k * k), R[1] = s * (i * j - k * r), R[2] = s * (i * k + j * r);
  R[3] = s * (i * j + k * r), R[4] = 1 - s * (i * i + k * k), R[5] = s * (j * k - i * r);
  R[6] = s * (i * k - j * r), R[7] = s * (j * k + i * r), R[8] = 1 - s * (i * i + j * j);
}
template <class T>
inline void quaternion_to_matrix_backward(const T* q, const T* g, T* dq) {
  const T r = q[0], i = q[1], j = q[2], k = q[3];
  const T nn = r * r + i * i + j * j + k * k;
  const T s = T(2) / nn;
  // Each R entry is (1 −) s·poly(q): ds collects the polynomials, the dq terms differentiate them at fixed s.
  const T ds = -g[0] * (j * j + k * k) + g[1] * (i * j - k * r) + g[2] * (i * k + j * r) + g[3] * (i * j + k * r) -
               g[4] * (i * i + k * k) + g[5] * (j * k - i * r) + g[6] * (i * k - j * r) + g[7] * (j * k + i * r) -
               g[8] * (i * i + j * j);
  const T dr = s * (-g[1] * k + g[2] * j + g[3] * k - g[5] * i - g[6] * j + g[7] * i);
  const T di = s * (g[1] * j + g[2] * k + g[3] * j - 2 * g[4] * i - g[5] * r + g[6] * k + g[7] * r - 2 * g[8] * i);
  const T dj = s * (-2 * g[0] * j + g[1] * i + g[2] * r + g[3] * i + g[5] * k - g[6] * r + g[7] * k - 2 * g[8] * j);
  const T dk = s * (-2 * g[0] * k - g[1] * r + g[2] * i + g[3] * r - 2 * g[4] * k + g[5] * j + g[6] * i + g[7] * j);
  // s = 2 / nn, nn = ‖q‖² → dq += ds·(−2/nn²)·2q.
  const T dnn = ds * (T(-2) / (nn * nn));
  dq[0] += dr + dnn * 2 * r;
  dq[1] += di + dnn * 2 * i;
  dq[2] += dj + dnn * 2 * j;
  dq[3] += dk + dnn * 2 * k;
}

// ---------------------------------------------------------------------------------------------
// Matrix → quaternion, old pytorch3d (the StaCOM release's utils/rotation_conversions.py). R: (9) → q: (4).
// The argmax choice is returned through `chosen` for the backward to reuse (it recomputes it otherwise).
template <class T>
inline int matrix_to_quaternion_choice(const T* m, T* qabs, T* args) {
  args[0] = 1 + m[0] + m[4] + m[8];
  args[1] = 1 + m[0] - m[4] - m[8];
  args[2] = 1 - m[0] + m[4] - m[8];
  args[3] = 1 - m[0] - m[4] + m[8];
  for (int c = 0; c < 4; ++c) qabs[c] = args[c] > 0 ? std::sqrt(args[c]) : T(0);  // _sqrt_positive_part
  int best = 0;
  for (int c = 1; c < 4; ++c)
    if (qabs[c] > qabs[best]) best = c;  // first maximum, as torch.argmax
  return best;
}
// Row `c` of the candidate table quat_by_rijk, before the division.
template <class T>
inline void quaternion_candidate(const T* m, const T* qabs, int c, T* row) {
  switch (c) {
    case 0:
      row[0] = qabs[0] * qabs[0], row[1] = m[7] - m[5], row[2] = m[2] - m[6], row[3] = m[3] - m[1];
      break;
    case 1:
      row[0] = m[7] - m[5], row[1] = qabs[1] * qabs[1], row[2] = m[3] + m[1], row[3] = m[2] + m[6];
      break;
    case 2:
      row[0] = m[2] - m[6], row[1] = m[3] + m[1], row[2] = qabs[2] * qabs[2], row[3] = m[5] + m[7];
      break;
    default:
      row[0] = m[3] - m[1], row[1] = m[6] + m[2], row[2] = m[7] + m[5], row[3] = qabs[3] * qabs[3];
      break;
  }
}
template <class T>
inline void matrix_to_quaternion(const T* m, T* q) {
  T qabs[4], args[4], row[4];
  const int c = matrix_to_quaternion_choice(m, qabs, args);
  quaternion_candidate(m, qabs, c, row);
  const T denom = T(2) * std::max(qabs[c], T(0.1));
  for (int k = 0; k < 4; ++k) q[k] = row[k] / denom;
}
template <class T>
inline void matrix_to_quaternion_backward(const T* m, const T* dq, T* dm) {
  T qabs[4], args[4], row[4];
  const int c = matrix_to_quaternion_choice(m, qabs, args);
  quaternion_candidate(m, qabs, c, row);
  const T floor_val = T(0.1);
  const T denom = T(2) * std::max(qabs[c], floor_val);
  // q = row / denom.
  T drow[4];
  T ddenom = 0;
  for (int k = 0; k < 4; ++k) drow[k] = dq[k] / denom, ddenom -= dq[k] * row[k] / (denom * denom);
  // denom = 2·max(qabs_c, 0.1): the gradient reaches qabs_c only when it is above the floor.
  T dqabs = qabs[c] > floor_val ? 2 * ddenom : T(0);
  // Off-diagonal entries of the chosen row are ± sums of matrix entries; its diagonal entry is qabs_c².
  switch (c) {
    case 0:
      dqabs += 2 * qabs[0] * drow[0];
      dm[7] += drow[1], dm[5] -= drow[1];
      dm[2] += drow[2], dm[6] -= drow[2];
      dm[3] += drow[3], dm[1] -= drow[3];
      break;
    case 1:
      dm[7] += drow[0], dm[5] -= drow[0];
      dqabs += 2 * qabs[1] * drow[1];
      dm[3] += drow[2], dm[1] += drow[2];
      dm[2] += drow[3], dm[6] += drow[3];
      break;
    case 2:
      dm[2] += drow[0], dm[6] -= drow[0];
      dm[3] += drow[1], dm[1] += drow[1];
      dqabs += 2 * qabs[2] * drow[2];
      dm[5] += drow[3], dm[7] += drow[3];
      break;
    default:
      dm[3] += drow[0], dm[1] -= drow[0];
      dm[6] += drow[1], dm[2] += drow[1];
      dm[7] += drow[2], dm[5] += drow[2];
      dqabs += 2 * qabs[3] * drow[3];
      break;
  }
  // qabs_c = sqrt(args_c) where args_c > 0 (else 0, no gradient).
  if (args[c] > 0) {
    const T dargs = dqabs * T(0.5) / qabs[c];
    static constexpr int kSign[4][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
    dm[0] += kSign[c][0] * dargs;
    dm[4] += kSign[c][1] * dargs;
    dm[8] += kSign[c][2] * dargs;
  }
}

// ---------------------------------------------------------------------------------------------
// Quaternion → axis-angle (pytorch3d). q: (4) → aa: (3).
template <class T>
inline void quaternion_to_axis_angle(const T* q, T* aa) {
  const T n = std::sqrt(dot3(q + 1, q + 1));
  const T half = std::atan2(n, q[0]);
  const T angle = 2 * half;
  const T f = std::fabs(angle) < T(1e-6) ? T(0.5) - angle * angle / 48 : std::sin(half) / angle;
  for (int k = 0; k < 3; ++k) aa[k] = q[1 + k] / f;
}
template <class T>
inline void quaternion_to_axis_angle_backward(const T* q, const T* daa, T* dq) {
  const T* v = q + 1;
  const T n = std::sqrt(dot3(v, v));
  const T half = std::atan2(n, q[0]);
  const T angle = 2 * half;
  const bool small = std::fabs(angle) < T(1e-6);
  const T f = small ? T(0.5) - angle * angle / 48 : std::sin(half) / angle;
  // aa = v / f.
  const T df = -dot3(daa, v) / (f * f);
  T dv[3] = {daa[0] / f, daa[1] / f, daa[2] / f};
  // f(half, angle) with angle = 2·half: small branch f = 1/2 − angle²/48, else sin(half)/angle.
  const T dhalf =
      small ? 2 * df * (-angle / 24) : df * std::cos(half) / angle - 2 * df * std::sin(half) / (angle * angle);
  // half = atan2(n, w): ∂/∂n = w/(n² + w²), ∂/∂w = −n/(n² + w²).
  const T r2 = n * n + q[0] * q[0];
  const T dn = r2 > 0 ? dhalf * q[0] / r2 : T(0);
  const T dw = r2 > 0 ? -dhalf * n / r2 : T(0);
  // n = ‖v‖ (torch gives a zero gradient at n = 0).
  if (n > 0)
    for (int k = 0; k < 3; ++k) dv[k] += dn * v[k] / n;
  dq[0] += dw;
  for (int k = 0; k < 3; ++k) dq[1 + k] += dv[k];
}

// Matrix → axis-angle = matrix_to_quaternion then quaternion_to_axis_angle (what the release does).
template <class T>
inline void matrix_to_axis_angle(const T* R, T* aa) {
  T q[4];
  matrix_to_quaternion(R, q);
  quaternion_to_axis_angle(q, aa);
}
template <class T>
inline void matrix_to_axis_angle_backward(const T* R, const T* daa, T* dR) {
  T q[4], dq[4] = {0, 0, 0, 0};
  matrix_to_quaternion(R, q);
  quaternion_to_axis_angle_backward(q, daa, dq);
  matrix_to_quaternion_backward(R, dq, dR);
}

// ---------------------------------------------------------------------------------------------
// Tape ops. x: (…, in) → y: (…, out), rows independent.
Var rot6d_to_matrix(Tape& tape, Var d6);          // (…, 6) → (…, 9)
Var matrix_to_rot6d(Tape& tape, Var R);           // (…, 9) → (…, 6)
Var axis_angle_to_matrix(Tape& tape, Var aa);     // (…, 3) → (…, 9)
Var matrix_to_axis_angle(Tape& tape, Var R);      // (…, 9) → (…, 3)
Var matrix_to_quaternion(Tape& tape, Var R);      // (…, 9) → (…, 4)
Var quaternion_to_matrix(Tape& tape, Var q);      // (…, 4) → (…, 9)
Var quaternion_to_axis_angle(Tape& tape, Var q);  // (…, 4) → (…, 3)

}  // namespace stacom::body
