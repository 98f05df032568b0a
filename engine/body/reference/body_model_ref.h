// engine/body/reference/body_model_ref.h — naive reference of the body forward (body_model.h body_forward),
// templated on the scalar type: smplx's structure written out literally (dense skinning weights, joints
// regressed from the shaped vertices, 4×4 transforms), one body at a time. The tests check the optimised
// path against it.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/body/body_model.h"

namespace stacom::body {

// One body. rotations: (J, 9) all joints; betas: (nb); transl: (3) → vertices: (V, 3), joints: (J, 3).
template <class T>
void lbs_reference(const BodyModel& m, const T* rotations, const T* betas, int nb, const T* transl, T* vertices,
                   T* joints) {
  const int V = m.num_vertices, J = m.num_joints, B = m.num_betas, P = m.num_pose_features;
  // v_shaped = v_template + shapedirs·β                                          (V, 3)
  std::vector<T> v_shaped(static_cast<size_t>(V) * 3);
  for (int v = 0; v < V; ++v)
    for (int k = 0; k < 3; ++k) {
      T acc = T(m.v_template[v * 3 + k]);
      for (int b = 0; b < nb; ++b) acc += T(m.shapedirs[(static_cast<size_t>(v) * 3 + k) * B + b]) * betas[b];
      v_shaped[v * 3 + k] = acc;
    }
  // J = J_regressor·v_shaped                                                      (J, 3)
  std::vector<T> Jrest(static_cast<size_t>(J) * 3, T(0));
  for (int j = 0; j < J; ++j)
    for (int32_t e = m.j_regressor.row_begin[j]; e < m.j_regressor.row_begin[j + 1]; ++e)
      for (int k = 0; k < 3; ++k) Jrest[j * 3 + k] += T(m.j_regressor.val[e]) * v_shaped[m.j_regressor.col[e] * 3 + k];
  // v_posed = v_shaped + posedirs·(R_{1..} − I)                                    (V, 3)
  std::vector<T> pf(static_cast<size_t>(P));
  for (int j = 1; j < J; ++j)
    for (int i = 0; i < 9; ++i) pf[(j - 1) * 9 + i] = rotations[j * 9 + i] - (i % 4 == 0 ? T(1) : T(0));
  std::vector<T> v_posed = v_shaped;
  for (size_t r = 0; r < static_cast<size_t>(V) * 3; ++r)
    for (int p = 0; p < P; ++p) v_posed[r] += T(m.posedirs_vmajor[r * P + p]) * pf[p];
  // 4×4 chain: G_j = G_p·[[R_j, J_j − J_p], [0, 1]]                                (J, 16)
  std::vector<T> G(static_cast<size_t>(J) * 16, T(0));
  for (int j = 0; j < J; ++j) {
    T L[16] = {};
    const int p = m.parents[j];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) L[r * 4 + c] = rotations[j * 9 + r * 3 + c];
      L[r * 4 + 3] = Jrest[j * 3 + r] - (p >= 0 ? Jrest[p * 3 + r] : T(0));
    }
    L[15] = 1;
    if (p < 0) {
      for (int i = 0; i < 16; ++i) G[j * 16 + i] = L[i];
    } else {
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) {
          T acc = 0;
          for (int q = 0; q < 4; ++q) acc += G[p * 16 + r * 4 + q] * L[q * 4 + c];
          G[j * 16 + r * 4 + c] = acc;
        }
    }
  }
  // A_j = G_j − [0 | G_j·[J_j; 0]]                                                 (J, 16)
  std::vector<T> A = G;
  for (int j = 0; j < J; ++j)
    for (int r = 0; r < 4; ++r) {
      T acc = 0;
      for (int q = 0; q < 3; ++q) acc += G[j * 16 + r * 4 + q] * Jrest[j * 3 + q];
      A[j * 16 + r * 4 + 3] -= acc;
    }
  // T_v = Σ_j W_vj·A_j (dense), v = T_v·[v_posed; 1] + transl                     (V, 3)
  for (int v = 0; v < V; ++v) {
    T Tv[16] = {};
    for (int j = 0; j < J; ++j)
      for (int i = 0; i < 16; ++i) Tv[i] += T(m.weights[static_cast<size_t>(v) * J + j]) * A[j * 16 + i];
    for (int r = 0; r < 3; ++r)
      vertices[v * 3 + r] = Tv[r * 4] * v_posed[v * 3] + Tv[r * 4 + 1] * v_posed[v * 3 + 1] +
                            Tv[r * 4 + 2] * v_posed[v * 3 + 2] + Tv[r * 4 + 3] + transl[r];
  }
  for (int j = 0; j < J; ++j)
    for (int r = 0; r < 3; ++r) joints[j * 3 + r] = G[j * 16 + r * 4 + 3] + transl[r];
}

}  // namespace stacom::body
