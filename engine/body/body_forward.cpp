// engine/body/body_forward.cpp — body_forward (body_model.h): the batched forward/backward drivers over the
// per-body kernels of lbs.h, and the fused tape op. Every body is computed by one thread in a fixed order.
#include <algorithm>
#include <array>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/body/body_model.h"
#include "engine/body/lbs.h"

namespace stacom::body {

namespace {

// Which vertices a forward skins: all of them (full mesh) or the keypoint plan's subset.
struct VertexSet {
  bool full = false;
  int count = 0;
  const int32_t* ids = nullptr;  // (count), null when full
  int vertex(int i) const { return full ? i : ids[i]; }
};

VertexSet vertex_set(const BodyModel& m, const BodyRequest& req) {
  VertexSet s;
  if (req.vertices) {
    s.full = true;
    s.count = m.num_vertices;
  } else if (req.keypoints) {
    s.count = static_cast<int>(req.keypoints->vertices.size());
    s.ids = req.keypoints->vertices.data();
  }
  return s;
}

struct BatchShapes {
  int64_t N = 0;
  int Jr = 0, nb = 0;
};

BatchShapes check_inputs(const BodyModel& m, const Tensor& rot, const Tensor& betas, const Tensor& transl,
                         const BodyRequest& req) {
  BatchShapes b;
  if (rot.ndim() != 3 || rot.dim(2) != 9 || rot.dim(1) < 1 || rot.dim(1) > m.num_joints)
    throw std::invalid_argument("body_forward: rotations must be (N, Jr, 9) with 1 <= Jr <= " +
                                std::to_string(m.num_joints) + ", got " + rot.shape().str());
  b.N = rot.dim(0);
  b.Jr = static_cast<int>(rot.dim(1));
  if (!betas.empty()) {
    if (betas.ndim() != 2 || betas.dim(0) != b.N || betas.dim(1) > m.num_betas)
      throw std::invalid_argument("body_forward: betas must be (N, nb) with N = " + std::to_string(b.N) +
                                  " and nb <= " + std::to_string(m.num_betas) + ", got " + betas.shape().str());
    b.nb = static_cast<int>(betas.dim(1));
  }
  if (!transl.empty() && (transl.ndim() != 2 || transl.dim(0) != b.N || transl.dim(1) != 3))
    throw std::invalid_argument("body_forward: transl must be (N, 3), got " + transl.shape().str());
  if (req.keypoints && req.keypoints->regressor.cols != m.num_vertices)
    throw std::invalid_argument("body_forward: keypoint regressor does not match the model's vertex count");
  return b;
}

// Forward over N bodies. Outputs: joints (N, J, 3); keypoints (N, K, 3) or null; verts_out (N, S, 3) — the full
// mesh when S = V, else the subset's skinned vertices (scratch); pose_state (N, pose_state_size) and
// vposed (N, S, 3) are saved for the backward (vposed may be null).
void run_forward(const BodyModel& m, const BatchShapes& bs, const float* rot, const float* betas, const float* transl,
                 const BodyRequest& req, const VertexSet& vs, float* joints, float* keypoints, float* verts_out,
                 float* pose_state, float* vposed) {
  const int J = m.num_joints;
  const size_t pss = lbs::pose_state_size(J);
  const KeypointPlan* kp = req.keypoints;
#pragma omp parallel for schedule(static)
  for (int64_t n = 0; n < bs.N; ++n) {
    const lbs::PoseBuffers<float> s = lbs::pose_buffers(pose_state + n * pss, J);
    const float* bet = betas ? betas + n * bs.nb : nullptr;
    const float zero3[3] = {0, 0, 0};
    const float* tr = transl ? transl + n * 3 : zero3;
    lbs::pose_forward<float>(m, rot + n * bs.Jr * 9, bs.Jr, bet, bs.nb, s);
    for (int j = 0; j < J; ++j)
      for (int k = 0; k < 3; ++k) joints[(n * J + j) * 3 + k] = s.tg[j * 3 + k] + tr[k];
    float* vo = verts_out ? verts_out + n * vs.count * 3 : nullptr;
    for (int i = 0; i < vs.count; ++i) {
      float vp_local[3];
      float* vp = vposed ? vposed + (n * vs.count + i) * 3 : vp_local;
      float out[3];
      lbs::skin_vertex<float>(m, vs.vertex(i), s, bet, bs.nb, vp, out);
      for (int k = 0; k < 3; ++k) vo[i * 3 + k] = out[k] + tr[k];
    }
    if (kp) {
      const int K = kp->num_keypoints();
      for (int q = 0; q < K; ++q) {
        float acc[3] = {0, 0, 0};
        for (int32_t e = kp->regressor.row_begin[q]; e < kp->regressor.row_begin[q + 1]; ++e) {
          const int32_t local = vs.full ? kp->regressor.col[e] : kp->local_col[e];
          const float w = kp->regressor.val[e];
          for (int k = 0; k < 3; ++k) acc[k] += w * vo[local * 3 + k];
        }
        for (int k = 0; k < 3; ++k) keypoints[(n * K + q) * 3 + k] = acc[k];
      }
    }
  }
}

// Backward over N bodies: output gradients (any may be null) → adds into drot (N, Jr, 9), dbetas (N, nb),
// dtransl (N, 3) (any may be null).
void run_backward(const BodyModel& m, const BatchShapes& bs, const BodyRequest& req, const VertexSet& vs,
                  const float* pose_state, const float* vposed, const float* djoints, const float* dkp,
                  const float* dverts, float* drot, float* dbetas, float* dtransl) {
  const int J = m.num_joints, P = m.num_pose_features;
  const size_t pss = lbs::pose_state_size(J);
  const KeypointPlan* kp = req.keypoints;
  const bool vertex_grads = (dverts && vs.full) || (dkp && kp);
#pragma omp parallel
  {
    std::vector<float> dA(static_cast<size_t>(J) * 12);              // (J, 12)
    std::vector<float> dpf(static_cast<size_t>(P));                  // (P)
    std::vector<float> scratch(lbs::pose_backward_scratch_size(J));  // (J, 24)
    std::vector<float> g(static_cast<size_t>(vs.count) * 3);         // (S, 3) gradient of each skinned vertex
    std::vector<float> drot_local(static_cast<size_t>(bs.Jr) * 9);   // (Jr, 9)
    std::vector<float> dbeta_local(static_cast<size_t>(bs.nb));      // (nb)
#pragma omp for schedule(static)
    for (int64_t n = 0; n < bs.N; ++n) {
      const lbs::PoseBuffers<float> s = lbs::pose_buffers(const_cast<float*>(pose_state) + n * pss, J);
      std::fill(dA.begin(), dA.end(), 0.0f);
      std::fill(dpf.begin(), dpf.end(), 0.0f);
      std::fill(drot_local.begin(), drot_local.end(), 0.0f);
      std::fill(dbeta_local.begin(), dbeta_local.end(), 0.0f);
      float dt[3] = {0, 0, 0};
      if (djoints)
        for (int j = 0; j < J; ++j)
          for (int k = 0; k < 3; ++k) dt[k] += djoints[(n * J + j) * 3 + k];
      if (vertex_grads) {
        // Gradient of every skinned vertex: its own output gradient plus the regressor's transpose.
        if (dverts && vs.full)
          std::copy(dverts + n * vs.count * 3, dverts + (n + 1) * vs.count * 3, g.begin());
        else
          std::fill(g.begin(), g.end(), 0.0f);
        if (dkp && kp) {
          const int K = kp->num_keypoints();
          for (int q = 0; q < K; ++q)
            for (int32_t e = kp->regressor.row_begin[q]; e < kp->regressor.row_begin[q + 1]; ++e) {
              const int32_t local = vs.full ? kp->regressor.col[e] : kp->local_col[e];
              const float w = kp->regressor.val[e];
              for (int k = 0; k < 3; ++k) g[local * 3 + k] += w * dkp[(n * K + q) * 3 + k];
            }
        }
        for (int i = 0; i < vs.count; ++i) {
          const float* gi = &g[static_cast<size_t>(i) * 3];
          if (gi[0] == 0.0f && gi[1] == 0.0f && gi[2] == 0.0f) continue;  // untouched vertex: adds nothing
          for (int k = 0; k < 3; ++k) dt[k] += gi[k];                     // out_v = M_v·vp + transl
          lbs::skin_vertex_backward<float>(m, vs.vertex(i), s, vposed + (n * vs.count + i) * 3, gi, dA.data(),
                                           dpf.data(), dbeta_local.data(), bs.nb);
        }
      }
      lbs::pose_backward<float>(m, s, djoints ? djoints + n * J * 3 : nullptr, dA.data(), dpf.data(), drot_local.data(),
                                bs.Jr, dbeta_local.data(), bs.nb, scratch.data());
      if (drot)
        for (int i = 0; i < bs.Jr * 9; ++i) drot[n * bs.Jr * 9 + i] += drot_local[i];
      if (dbetas)
        for (int b = 0; b < bs.nb; ++b) dbetas[n * bs.nb + b] += dbeta_local[b];
      if (dtransl)
        for (int k = 0; k < 3; ++k) dtransl[n * 3 + k] += dt[k];
    }
  }
}

}  // namespace

BodyOutputs body_forward(const BodyModel& m, const Tensor& rotations, const Tensor& betas, const Tensor& transl,
                         const BodyRequest& req) {
  const BatchShapes bs = check_inputs(m, rotations, betas, transl, req);
  const VertexSet vs = vertex_set(m, req);
  const Tensor rot_c = rotations.contiguous();
  const Tensor bet_c = betas.empty() ? Tensor() : betas.contiguous();
  const Tensor tr_c = transl.empty() ? Tensor() : transl.contiguous();
  BodyOutputs out;
  out.joints = Tensor({bs.N, m.num_joints, 3});
  if (req.keypoints) out.keypoints = Tensor({bs.N, req.keypoints->num_keypoints(), 3});
  Tensor verts({bs.N, vs.count, 3});  // (N, S, 3): the full mesh when requested, else scratch
  std::vector<float> pose_state(static_cast<size_t>(bs.N) * lbs::pose_state_size(m.num_joints));
  run_forward(m, bs, rot_c.data(), bet_c.empty() ? nullptr : bet_c.data(), tr_c.empty() ? nullptr : tr_c.data(), req,
              vs, out.joints.data(), req.keypoints ? out.keypoints.data() : nullptr, verts.data(), pose_state.data(),
              nullptr);
  if (req.vertices) out.vertices = verts;
  return out;
}

BodyVars body_forward(Tape& tape, const BodyModel& m, Var rotations, Var betas, Var transl, const BodyRequest& req) {
  const Tensor rot_c = tape.value(rotations).contiguous();
  const Tensor bet_c = betas.valid() ? tape.value(betas).contiguous() : Tensor();
  const Tensor tr_c = transl.valid() ? tape.value(transl).contiguous() : Tensor();
  const BatchShapes bs = check_inputs(m, rot_c, bet_c, tr_c, req);
  const VertexSet vs = vertex_set(m, req);
  const int J = m.num_joints;
  const int K = req.keypoints ? req.keypoints->num_keypoints() : 0;
  Arena& arena = tape.arena();

  // packed: [joints (N, J, 3) | keypoints (N, K, 3) | vertices (N, V, 3) when requested].
  const int64_t n_joints = bs.N * J * 3, n_kp = bs.N * K * 3, n_verts = req.vertices ? bs.N * vs.count * 3 : 0;
  Tensor packed = arena.alloc(Shape{n_joints + n_kp + n_verts});
  Tensor subset_verts = req.vertices ? Tensor() : arena.alloc(Shape{bs.N, vs.count, 3});  // (N, S, 3) scratch
  Tensor pose_state = arena.alloc(Shape{bs.N, static_cast<int64_t>(lbs::pose_state_size(J))});
  Tensor vposed = arena.alloc(Shape{bs.N, vs.count, 3});  // (N, S, 3) posed rest vertices, for the backward
  float* verts_out = req.vertices ? packed.data() + n_joints + n_kp : subset_verts.data();
  run_forward(m, bs, rot_c.data(), bet_c.empty() ? nullptr : bet_c.data(), tr_c.empty() ? nullptr : tr_c.data(), req,
              vs, packed.data(), K ? packed.data() + n_joints : nullptr, verts_out, pose_state.data(), vposed.data());

  std::vector<Var> inputs{rotations};
  if (betas.valid()) inputs.push_back(betas);
  if (transl.valid()) inputs.push_back(transl);
  // Which outputs the reverse sweep reached (set by the view nodes, which run before the packed node).
  auto reached = std::make_shared<std::array<bool, 3>>(std::array<bool, 3>{false, false, false});
  const BodyModel* model = &m;
  const BodyRequest request = req;
  Var packed_var = tape.record(packed, inputs, [=](Tape& t, const Tensor& dy) {
    Tensor* gr = t.grad_for(rotations);
    Tensor* gb = betas.valid() ? t.grad_for(betas) : nullptr;
    Tensor* gt = transl.valid() ? t.grad_for(transl) : nullptr;
    const float* d = dy.data();
    run_backward(*model, bs, request, vs, pose_state.data(), vposed.data(), (*reached)[0] ? d : nullptr,
                 (*reached)[1] ? d + n_joints : nullptr, (*reached)[2] ? d + n_joints + n_kp : nullptr,
                 gr ? gr->data() : nullptr, gb ? gb->data() : nullptr, gt ? gt->data() : nullptr);
  });
  auto view = [&](int which, int64_t offset, const Shape& shape) {
    const int64_t count = shape.numel();
    return tape.record(Tensor::wrap(packed.data() + offset, shape), {packed_var}, [=](Tape& t, const Tensor& dy) {
      Tensor* g = t.grad_for(packed_var);
      if (!g) return;
      (*reached)[which] = true;
      float* gp = g->data() + offset;
      const float* dp = dy.data();
      for (int64_t i = 0; i < count; ++i) gp[i] += dp[i];
    });
  };
  BodyVars out;
  out.joints = view(0, 0, Shape{bs.N, J, 3});
  if (K) out.keypoints = view(1, n_joints, Shape{bs.N, K, 3});
  if (req.vertices) out.vertices = view(2, n_joints + n_kp, Shape{bs.N, vs.count, 3});
  return out;
}

}  // namespace stacom::body
