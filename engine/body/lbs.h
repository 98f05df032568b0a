// engine/body/lbs.h — the per-body kernels of the SMPL-X forward and backward, templated on the scalar type
// (float in the engine's batched driver in body_model.cpp, double in the gradient checks).
//
// One body's forward, in the order of the published algorithm:
//   J_rest = J_template + J_shapedirs·β                        (joint regression of the shaped template, precomputed)
//   G_0 = [R_0 | J_0],  G_j = G_p(j) · [R_j | J_j − J_p(j)]    (forward kinematics; Rg = rotation, tg = translation)
//   A_j = [Rg_j | tg_j − Rg_j·J_j]                             (skinning transform: undoes the rest position)
//   per vertex v: vs = v_template + shapedirs·β,  vp = vs + posedirs·(R_{1..} − I),
//                 M_v = Σ_j w_vj·A_j,  out_v = M_v·[vp; 1]     (linear blend skinning; translation added by caller)
// Posed joints are tg (plus translation). The backward functions sit beside their forwards and invert them
// line by line; they ADD into their output gradients.
#pragma once

#include <cstddef>
#include <cstdint>

#include "engine/body/body_model.h"

namespace stacom::body::lbs {

// Per-body pose state laid out in one flat block (so the batched driver can keep it in an arena).
template <class T>
struct PoseBuffers {
  T* R;             // (J, 9) local rotations of all joints
  T* joints_rest;   // (J, 3) joints of the shaped rest body
  T* Rg;            // (J, 9) global rotations
  T* tg;            // (J, 3) posed joint positions (before translation)
  T* A;             // (J, 12) skinning transforms, rows [Rg | tg − Rg·J_rest]
  T* pose_feature;  // (P = 9·(J − 1)) R_j − I for j ≥ 1, row-major
};
inline size_t pose_state_size(int J) { return static_cast<size_t>(J) * 36 + static_cast<size_t>(9) * (J - 1); }
template <class T>
PoseBuffers<T> pose_buffers(T* base, int J) {
  PoseBuffers<T> b;
  b.R = base;
  b.joints_rest = b.R + 9 * J;
  b.Rg = b.joints_rest + 3 * J;
  b.tg = b.Rg + 9 * J;
  b.A = b.tg + 3 * J;
  b.pose_feature = b.A + 12 * J;
  return b;
}
// Scratch the pose backward needs: dRg (J, 9), dtg (J, 3), dJ (J, 3), dR (J, 9).
inline size_t pose_backward_scratch_size(int J) { return static_cast<size_t>(J) * 24; }

// ---------------------------------------------------------------------------------------------
// Pose forward: rotations of joints 0..Jr−1 given (rot_given: (Jr, 9)), the rest from the model's defaults.
template <class T>
void pose_forward(const BodyModel& m, const T* rot_given, int Jr, const T* betas, int nb, const PoseBuffers<T>& s) {
  const int J = m.num_joints, B = m.num_betas;
  for (int j = 0; j < J; ++j)
    for (int i = 0; i < 9; ++i) s.R[j * 9 + i] = j < Jr ? rot_given[j * 9 + i] : T(m.default_rotations[j * 9 + i]);
  // J_rest = J_template + J_shapedirs·β.
  for (int j = 0; j < J; ++j)
    for (int k = 0; k < 3; ++k) {
      T acc = T(m.j_template[j * 3 + k]);
      const float* sd = &m.j_shapedirs[(static_cast<size_t>(j) * 3 + k) * B];
      for (int b = 0; b < nb; ++b) acc += T(sd[b]) * betas[b];
      s.joints_rest[j * 3 + k] = acc;
    }
  // Forward kinematics along the tree (parents come before children).
  for (int j = 0; j < J; ++j) {
    const int p = m.parents[j];
    T* Rg = s.Rg + j * 9;
    T* tg = s.tg + j * 3;
    const T* R = s.R + j * 9;
    if (p < 0) {
      for (int i = 0; i < 9; ++i) Rg[i] = R[i];
      for (int k = 0; k < 3; ++k) tg[k] = s.joints_rest[j * 3 + k];
      continue;
    }
    const T* Rp = s.Rg + p * 9;
    const T* tp = s.tg + p * 3;
    T rel[3];
    for (int k = 0; k < 3; ++k) rel[k] = s.joints_rest[j * 3 + k] - s.joints_rest[p * 3 + k];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c)
        Rg[r * 3 + c] = Rp[r * 3] * R[c] + Rp[r * 3 + 1] * R[3 + c] + Rp[r * 3 + 2] * R[6 + c];
      tg[r] = Rp[r * 3] * rel[0] + Rp[r * 3 + 1] * rel[1] + Rp[r * 3 + 2] * rel[2] + tp[r];
    }
  }
  // A_j = [Rg_j | tg_j − Rg_j·J_j].
  for (int j = 0; j < J; ++j) {
    const T* Rg = s.Rg + j * 9;
    const T* Jr3 = s.joints_rest + j * 3;
    T* A = s.A + j * 12;
    for (int r = 0; r < 3; ++r) {
      A[r * 4 + 0] = Rg[r * 3 + 0];
      A[r * 4 + 1] = Rg[r * 3 + 1];
      A[r * 4 + 2] = Rg[r * 3 + 2];
      A[r * 4 + 3] = s.tg[j * 3 + r] - (Rg[r * 3] * Jr3[0] + Rg[r * 3 + 1] * Jr3[1] + Rg[r * 3 + 2] * Jr3[2]);
    }
  }
  // Pose feature R_j − I, j ≥ 1.
  for (int j = 1; j < J; ++j)
    for (int i = 0; i < 9; ++i) s.pose_feature[(j - 1) * 9 + i] = s.R[j * 9 + i] - (i % 4 == 0 ? T(1) : T(0));
}

// Pose backward. Inputs: dtg_posed (J, 3) gradient of the posed joints (may be null), dA (J, 12) accumulated by
// skin_vertex_backward, dpf (P) likewise (may be null). Adds into drot_given (Jr, 9) and dbetas (nb).
template <class T>
void pose_backward(const BodyModel& m, const PoseBuffers<T>& s, const T* dtg_posed, const T* dA, const T* dpf,
                   T* drot_given, int Jr, T* dbetas, int nb, T* scratch) {
  const int J = m.num_joints, B = m.num_betas;
  T* dRg = scratch;      // (J, 9)
  T* dtg = dRg + 9 * J;  // (J, 3)
  T* dJ = dtg + 3 * J;   // (J, 3)
  T* dR = dJ + 3 * J;    // (J, 9)
  for (size_t i = 0; i < pose_backward_scratch_size(J); ++i) scratch[i] = 0;
  // Inverts A_j = [Rg_j | tg_j − Rg_j·J_j]: dRg += dA[:, :3] − dA[:, 3]·J_jᵀ, dtg += dA[:, 3], dJ −= Rg_jᵀ·dA[:, 3].
  for (int j = 0; j < J; ++j) {
    const T* a = dA + j * 12;
    const T* Rg = s.Rg + j * 9;
    const T* Jr3 = s.joints_rest + j * 3;
    for (int r = 0; r < 3; ++r) {
      const T dt = a[r * 4 + 3];
      for (int c = 0; c < 3; ++c) {
        dRg[j * 9 + r * 3 + c] += a[r * 4 + c] - dt * Jr3[c];
        dJ[j * 3 + c] -= Rg[r * 3 + c] * dt;
      }
      dtg[j * 3 + r] += dt;
    }
  }
  if (dtg_posed)
    for (int i = 0; i < 3 * J; ++i) dtg[i] += dtg_posed[i];
  // Inverts the FK chain in reverse order (every child is processed before its parent):
  //   Rg_j = Rg_p·R_j      → dRg_p += dRg_j·R_jᵀ,   dR_j += Rg_pᵀ·dRg_j
  //   tg_j = Rg_p·rel + tg_p → dRg_p += dtg_j·relᵀ, drel = Rg_pᵀ·dtg_j, dtg_p += dtg_j
  //   rel = J_j − J_p      → dJ_j += drel, dJ_p −= drel
  for (int j = J - 1; j >= 0; --j) {
    const int p = m.parents[j];
    const T* gR = dRg + j * 9;
    const T* gt = dtg + j * 3;
    if (p < 0) {  // G_0 = [R_0 | J_0]
      for (int i = 0; i < 9; ++i) dR[j * 9 + i] += gR[i];
      for (int k = 0; k < 3; ++k) dJ[j * 3 + k] += gt[k];
      continue;
    }
    const T* R = s.R + j * 9;
    const T* Rp = s.Rg + p * 9;
    T rel[3];
    for (int k = 0; k < 3; ++k) rel[k] = s.joints_rest[j * 3 + k] - s.joints_rest[p * 3 + k];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        dRg[p * 9 + r * 3 + c] +=
            gR[r * 3] * R[c * 3] + gR[r * 3 + 1] * R[c * 3 + 1] + gR[r * 3 + 2] * R[c * 3 + 2] + gt[r] * rel[c];
        dR[j * 9 + r * 3 + c] += Rp[r] * gR[c] + Rp[3 + r] * gR[3 + c] + Rp[6 + r] * gR[6 + c];
      }
    for (int k = 0; k < 3; ++k) {
      const T drel = Rp[k] * gt[0] + Rp[3 + k] * gt[1] + Rp[6 + k] * gt[2];
      dJ[j * 3 + k] += drel;
      dJ[p * 3 + k] -= drel;
      dtg[p * 3 + k] += gt[k];
    }
  }
  // Inverts pose_feature = R_j − I.
  if (dpf)
    for (int j = 1; j < J; ++j)
      for (int i = 0; i < 9; ++i) dR[j * 9 + i] += dpf[(j - 1) * 9 + i];
  // Inverts J_rest = J_template + J_shapedirs·β.
  for (int j = 0; j < J; ++j)
    for (int k = 0; k < 3; ++k) {
      const float* sd = &m.j_shapedirs[(static_cast<size_t>(j) * 3 + k) * B];
      for (int b = 0; b < nb; ++b) dbetas[b] += T(sd[b]) * dJ[j * 3 + k];
    }
  // Only the given joints receive a gradient; the defaults are constants.
  for (int j = 0; j < Jr; ++j)
    for (int i = 0; i < 9; ++i) drot_given[j * 9 + i] += dR[j * 9 + i];
}

// ---------------------------------------------------------------------------------------------
// Σ_p pd[p]·pf[p] over the P = 9·(J − 1) pose features of one vertex coordinate. A single running sum is a
// serial chain of P dependent adds (latency-bound, and not vectorised without -ffast-math); eight partial sums
// folded in a fixed order are independent lanes the compiler vectorises, with the same result on any thread
// count.
template <class T>
T pose_corrective_dot(const float* pd, const T* pf, int P) {
  T part[8] = {T(0), T(0), T(0), T(0), T(0), T(0), T(0), T(0)};
  int p = 0;
  for (; p + 8 <= P; p += 8)
    for (int l = 0; l < 8; ++l) part[l] += T(pd[p + l]) * pf[p + l];
  for (int l = 0; p < P; ++p, ++l) part[l] += T(pd[p]) * pf[p];
  return ((part[0] + part[4]) + (part[1] + part[5])) + ((part[2] + part[6]) + (part[3] + part[7]));
}

// Skins one vertex: vposed (3) is saved for the backward; out (3) is M_v·[vp; 1] (translation not added).
template <class T>
void skin_vertex(const BodyModel& m, int v, const PoseBuffers<T>& s, const T* betas, int nb, T* vposed, T* out) {
  const int B = m.num_betas, P = m.num_pose_features;
  for (int k = 0; k < 3; ++k) {
    T acc = T(m.v_template[static_cast<size_t>(v) * 3 + k]);
    const float* sd = &m.shapedirs[(static_cast<size_t>(v) * 3 + k) * B];
    for (int b = 0; b < nb; ++b) acc += T(sd[b]) * betas[b];
    if (!m.posedirs_all_zero) {
      acc += pose_corrective_dot(&m.posedirs_vmajor[(static_cast<size_t>(v) * 3 + k) * P], s.pose_feature, P);
    }
    vposed[k] = acc;
  }
  T M[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  for (int32_t e = m.weights_sparse.row_begin[v]; e < m.weights_sparse.row_begin[v + 1]; ++e) {
    const T w = T(m.weights_sparse.val[e]);
    const T* A = s.A + m.weights_sparse.col[e] * 12;
    for (int i = 0; i < 12; ++i) M[i] += w * A[i];
  }
  for (int r = 0; r < 3; ++r)
    out[r] = M[r * 4] * vposed[0] + M[r * 4 + 1] * vposed[1] + M[r * 4 + 2] * vposed[2] + M[r * 4 + 3];
}

// Inverts skin_vertex for output gradient g (3): adds into dA (J, 12), dpf (P) and dbetas (nb).
template <class T>
void skin_vertex_backward(const BodyModel& m, int v, const PoseBuffers<T>& s, const T* vposed, const T* g, T* dA,
                          T* dpf, T* dbetas, int nb) {
  const int B = m.num_betas, P = m.num_pose_features;
  T M[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  for (int32_t e = m.weights_sparse.row_begin[v]; e < m.weights_sparse.row_begin[v + 1]; ++e) {
    const T w = T(m.weights_sparse.val[e]);
    const T* A = s.A + m.weights_sparse.col[e] * 12;
    for (int i = 0; i < 12; ++i) M[i] += w * A[i];
  }
  // out = M·[vp; 1] → dM = g·[vp; 1]ᵀ, dvp = M[:, :3]ᵀ·g.
  T dM[12];
  for (int r = 0; r < 3; ++r) {
    dM[r * 4 + 0] = g[r] * vposed[0];
    dM[r * 4 + 1] = g[r] * vposed[1];
    dM[r * 4 + 2] = g[r] * vposed[2];
    dM[r * 4 + 3] = g[r];
  }
  T dvp[3];
  for (int c = 0; c < 3; ++c) dvp[c] = M[c] * g[0] + M[4 + c] * g[1] + M[8 + c] * g[2];
  // M = Σ_j w_vj·A_j → dA_j += w_vj·dM.
  for (int32_t e = m.weights_sparse.row_begin[v]; e < m.weights_sparse.row_begin[v + 1]; ++e) {
    const T w = T(m.weights_sparse.val[e]);
    T* a = dA + m.weights_sparse.col[e] * 12;
    for (int i = 0; i < 12; ++i) a[i] += w * dM[i];
  }
  // vp = v_template + shapedirs·β + posedirs·pf → dβ += shapedirsᵀ·dvp, dpf += posedirsᵀ·dvp.
  for (int k = 0; k < 3; ++k) {
    const float* sd = &m.shapedirs[(static_cast<size_t>(v) * 3 + k) * B];
    for (int b = 0; b < nb; ++b) dbetas[b] += T(sd[b]) * dvp[k];
    if (!m.posedirs_all_zero && dpf) {
      const float* pd = &m.posedirs_vmajor[(static_cast<size_t>(v) * 3 + k) * P];
      for (int p = 0; p < P; ++p) dpf[p] += T(pd[p]) * dvp[k];
    }
  }
}

}  // namespace stacom::body::lbs
