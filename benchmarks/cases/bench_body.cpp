// benchmarks/cases/bench_body.cpp — the body model on the synthetic SMPL-X-format body, 2 persons × 128 frames
// (256 bodies), as the guidance uses it:
//   body_joints_fwd_bwd_256      6D (256, 22, 6) → matrices → joints + Halpe-26 keypoints by skinning only the
//                                regressor's vertices, then the backward to 6D, betas and translation (one
//                                guidance step's body work, docs/ARCHITECTURE.md §10);
//   body_fullmesh_fwd_bwd_256    the same gradient by skinning the full mesh first (the release's algorithm);
//   body_fullmesh_fwd_256        full-mesh forward (vertices + joints + keypoints), no tape.
//   *_posedirs                   the same on the synthetic body with seeded non-zero pose correctives (the real
//                                SMPL-X model has them; the synthetic one's are zero and skipped).
#include <memory>

#include "benchmarks/harness.h"
#include "engine/body/body_model.h"
#include "engine/body/rotations.h"
#include "engine/body/synthetic_body.h"
#include "kernels/arena.h"
#include "kernels/tape.h"
#include "weights_format/npy.h"

namespace {

using namespace stacom;
using namespace stacom::bench;

constexpr int64_t kBodies = 256;  // 2 persons × 128 frames

Tensor seeded(const Shape& shape, uint32_t seed, float scale) {
  Tensor t(shape);
  uint32_t s = seed;
  for (int64_t i = 0; i < t.numel(); ++i) {
    s = s * 1664525u + 1013904223u;  // LCG: inputs only need to be fixed, not good random numbers
    t.data()[i] = scale * (float(s >> 8) / float(1u << 24) * 2.0f - 1.0f);
  }
  return t;
}

struct GuidanceState {
  Tensor d6 = seeded({kBodies, 22, 6}, 1, 1.0f);   // d6: (256, 22, 6)
  Tensor betas = seeded({kBodies, 10}, 2, 1.0f);   // betas: (256, 10)
  Tensor transl = seeded({kBodies, 3}, 3, 1.0f);   // transl: (256, 3)
  Tensor dkp = seeded({kBodies, 26, 3}, 4, 1.0f);  // dkp: (256, 26, 3) gradient of the keypoints
  Arena arena;
};

// The synthetic body with seeded pose correctives of the real model's size (P = 486 per vertex coordinate).
const body::BodyModel& body_with_posedirs() {
  static const body::BodyModel model = [] {
    body::SyntheticBody b = body::make_synthetic_body();
    wf::NpyArray& pd = b.arrays.at("posedirs");
    const Tensor values = seeded({pd.numel()}, 5, 0.01f);
    pd = wf::NpyArray::from_float32(values.data(), pd.shape);
    return body::body_model_from_arrays(b.arrays, "synthetic+posedirs");
  }();
  return model;
}

Work guidance_work(bool full_mesh, bool posedirs) {
  auto st = std::make_shared<GuidanceState>();
  const body::BodyModel& model = posedirs ? body_with_posedirs() : body::default_body_model();
  const body::KeypointPlan& plan = body::default_halpe_plan();
  return Work([st, &model, &plan, full_mesh] {
    st->arena.reset();
    Tape tape(&st->arena);
    Var x = tape.input(st->d6, true), b = tape.input(st->betas, true), t = tape.input(st->transl, true);
    Var R = body::rot6d_to_matrix(tape, x);
    body::BodyVars out = body::body_forward(tape, model, R, b, t, {full_mesh, &plan});
    tape.backward(out.keypoints, &st->dkp);
    do_not_optimise(tape.grad(x).data());
  });
}

Case guidance_case(bool full_mesh, bool posedirs) {
  Case c;
  c.name =
      std::string(full_mesh ? "body_fullmesh_fwd_bwd_256" : "body_joints_fwd_bwd_256") + (posedirs ? "_posedirs" : "");
  c.description =
      std::string("synthetic body") + (posedirs ? " + pose correctives" : "") +
      ", 256 bodies: 6D → Halpe-26 keypoints + backward, " +
      (full_mesh ? "full-mesh skinning (the release's algorithm)" : "skinning only the regressor's vertices");
  c.setup = [full_mesh, posedirs](const Context&) { return guidance_work(full_mesh, posedirs); };
  return c;
}

}  // namespace

STACOM_BENCH_CASES(body) {
  std::vector<Case> cases;
  for (bool posedirs : {false, true}) {
    cases.push_back(guidance_case(false, posedirs));
    cases.push_back(guidance_case(true, posedirs));
  }
  Case full;
  full.name = "body_fullmesh_fwd_256";
  full.description = "synthetic body, 256 bodies: full-mesh forward (vertices, joints, Halpe-26), no tape";
  full.setup = [](const Context&) {
    auto R = std::make_shared<Tensor>(Tensor({kBodies, 22, 9}));  // R: (256, 22, 9)
    const Tensor d6 = seeded({kBodies, 22, 6}, 1, 1.0f);
    for (int64_t i = 0; i < kBodies * 22; ++i) body::rot6d_to_matrix(d6.data() + i * 6, R->data() + i * 9);
    auto betas = std::make_shared<Tensor>(seeded({kBodies, 10}, 2, 1.0f));
    auto transl = std::make_shared<Tensor>(seeded({kBodies, 3}, 3, 1.0f));
    return Work([R, betas, transl] {
      const body::BodyOutputs o =
          body::body_forward(body::default_body_model(), *R, *betas, *transl, {true, &body::default_halpe_plan()});
      do_not_optimise(o.vertices.data());
    });
  };
  cases.push_back(full);
  return cases;
}
