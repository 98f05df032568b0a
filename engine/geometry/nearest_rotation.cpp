// engine/geometry/nearest_rotation.cpp — see nearest_rotation.h.
#include "engine/geometry/nearest_rotation.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace stacom::geometry {

double orthonormality_error(const double* r) {
  double worst = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double dot = 0;  // (RᵀR)_ij = Σ_k R_ki R_kj
      for (int k = 0; k < 3; ++k) dot += r[k * 3 + i] * r[k * 3 + j];
      worst = std::max(worst, std::fabs(dot - (i == j ? 1.0 : 0.0)));
    }
  return worst;
}

void nearest_rotation(const double* m3x3, double* rotation) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = m3x3[i * 3 + j];
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0) u.col(2) *= -1.0;  // a reflection is not a rotation
  const Eigen::Matrix3d r = u * v.transpose();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rotation[i * 3 + j] = r(i, j);
}

}  // namespace stacom::geometry
