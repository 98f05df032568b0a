// engine/body/synthetic_body.h — the embedded default body: a deterministic stand-in for SMPL-X in exactly the
// SMPL-X .npz format, made in memory at first use (never committed, never downloaded).
//
// It has the real SMPL-X tree (55 joints, SMPL-X names and parents), adult proportions (1.70 m standing, Y up,
// facing +Z, rest T-pose with joints near the real model's), a closed surface of 4,328 vertices and 8,456 triangles built from
// closed swept tubes and ellipsoids (torso, neck, head with jaw and eyes, collars, arms, palms, 30 finger
// segments, legs, feet) that overlap at the joints, smooth skinning weights, 10 shape directions (stature, girth,
// leg and arm length, shoulder and hip width, belly, torso length, head size, limb thickness) plus 10 zero
// expression directions (the SMPL-X 1.0 layout, 20 columns), zero posedirs, a J_regressor that averages a ring
// of vertices centred on each joint (so it reproduces the joints from the template), identity hand PCA with zero
// hand means, and a Halpe-26 keypoint regressor over its vertices. It is NOT the SMPL-X model: real results need
// the licensed SMPL-X file (--body-model).
#pragma once

#include <map>
#include <string>

#include "engine/body/body_model.h"
#include "weights_format/npy.h"

namespace stacom::body {

extern const char* const kSmplxJointNames[kSmplxJoints];
extern const int kSmplxParents[kSmplxJoints];
constexpr int kHalpeKeypoints = 26;
extern const char* const kHalpeNames[kHalpeKeypoints];

struct SyntheticBody {
  std::map<std::string, wf::NpyArray> arrays;  // SMPL-X keys: v_template f J_regressor kintree_table weights
                                               // posedirs shapedirs hands_componentsl/r hands_meanl/r
  SparseRows halpe_regressor;                  // (26, V)
};
// Deterministic: every call gives the same arrays bit for bit.
SyntheticBody make_synthetic_body();

// The embedded default body and its Halpe plan, made once at first use (thread-safe, immutable afterwards).
const BodyModel& default_body_model();
const KeypointPlan& default_halpe_plan();

// Writes the synthetic model as an SMPL-X .npz (and, if halpe_npy is not empty, its Halpe regressor as a dense
// (26, V) float32 .npy like the release's J_regressor_halpe_smplx.npy).
void write_synthetic_body(const std::string& npz_path, const std::string& halpe_npy = "");

}  // namespace stacom::body
