// engine/geometry/nearest_rotation.h — 3×3 blocks that are only nearly rotations: how far a block is from
// orthonormal, and the rotation nearest to it in the Frobenius norm (the polar factor of its SVD). The
// trajectory loader repairs slightly non-orthonormal input poses with it, the scene export its object poses.
#pragma once

namespace stacom::geometry {

// Orthonormality error of a row-major 3×3 matrix: max |RᵀR − I|.
double orthonormality_error(const double* r3x3);

// The rotation nearest to the row-major 3×3 matrix m: U Vᵀ from m = U Σ Vᵀ (Eigen's JacobiSVD), with U's
// last column negated when U Vᵀ would be a reflection (det m < 0). rotation may be m itself.
void nearest_rotation(const double* m3x3, double* rotation3x3);

}  // namespace stacom::geometry
