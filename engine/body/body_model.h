// engine/body/body_model.h — the SMPL-X format body model: loading the official .npz, the batched forward
// (shape blend, joint regression, pose correctives, forward kinematics, linear blend skinning, translation),
// keypoint regressors, and the fused tape op whose backward gives joints/keypoints/vertices gradients with
// respect to rotations, betas and translation.
//
// The algorithm is the published SMPL/SMPL-X one (Loper et al. 2015, Pavlakos et al. 2019); the facts of its
// layout (posedirs reshaped to (P, V·3), pose feature = (R_j − I) for j ≥ 1 flattened row-major, the
// rel-joint transform chain, A_j = [G_j | t_j − G_j·J_j], translation added last) were read from vchoutas/smplx
// lbs.py and body_models.py. The release calls SMPL-X with use_pca=True, flat_hand_mean=False (so the hands
// take hands_mean) and, as loaded, zero PCA coefficients, jaw/eye poses and expression (docs/RELEASE_NETWORKS.md
// §6): joints a caller does not give take those defaults here, or the state a release checkpoint carries once
// apply_smplx_module_state has made it the defaults.
//
// Batching: a batch is N bodies (frames × persons flattened). Every body is computed by one thread in a fixed
// order, so results do not depend on the OpenMP thread count.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "kernels/tape.h"
#include "kernels/tensor.h"
#include "weights_format/npy.h"

namespace stacom::body {

constexpr int kSmplxJoints = 55;
constexpr int kSmplxBodyJoints = 22;  // global orientation + 21 body joints (what the networks predict)

// A sparse matrix by rows (CSR). Used for the joint regressor, the keypoint regressors and skinning weights.
struct SparseRows {
  int rows = 0, cols = 0;
  std::vector<int32_t> row_begin;  // (rows + 1)
  std::vector<int32_t> col;        // (nnz)
  std::vector<float> val;          // (nnz)

  int64_t nnz() const { return static_cast<int64_t>(col.size()); }
  // Keeps every entry that is not exactly zero (so products equal the dense ones bit for bit).
  static SparseRows from_dense(const float* dense, int rows, int cols);
  std::vector<float> to_dense() const;  // (rows, cols)
};

struct BodyModelOptions {
  int num_betas = 10;  // shape coefficients used (capped by the file's count)
};

// Immutable after loading (and after apply_smplx_module_state, which the engine calls once before any forward).
// Arrays are float32 whatever the file held.
struct BodyModel {
  std::string source;  // file path, or "synthetic"
  int num_vertices = 0, num_joints = 0, num_betas = 0;
  int shape_coeffs_in_file = 0, expression_coeffs_in_file = 0;  // the file's split (docs/ARCHITECTURE.md §4)
  int num_pose_features = 0;                                    // 9·(J − 1)
  bool posedirs_all_zero = false;                               // lets the forward skip pose correctives

  std::vector<int32_t> parents;          // (J) parents[0] = −1, parents[j] < j
  std::vector<float> v_template;         // (V, 3)
  std::vector<int32_t> faces;            // (F, 3)
  std::vector<float> shapedirs;          // (V, 3, B) the first B = num_betas shape columns
  std::vector<float> posedirs_vmajor;    // (V·3, P) posedirs transposed so one vertex's correctives are contiguous
  std::vector<float> weights;            // (V, J) dense skinning weights
  SparseRows weights_sparse;             // (V, J) the same, by vertex
  SparseRows j_regressor;                // (J, V)
  std::vector<float> j_template;         // (J, 3) = J_regressor · v_template
  std::vector<float> j_shapedirs;        // (J, 3, B) = J_regressor · shapedirs
  std::vector<float> default_rotations;  // (J, 9) of the joints a caller does not give: identity, the hand joints
                                         // from hands_mean (flat_hand_mean=False), or an applied module state
  std::vector<float> hands_mean;         // (90) [left 45, right 45] as the file has it (empty if none)
  std::vector<float> hands_components_left, hands_components_right;  // (45, 45) each, may be empty

  int64_t num_faces() const { return static_cast<int64_t>(faces.size() / 3); }
};

// Builds a model from SMPL-X arrays (keys v_template f J_regressor kintree_table weights posedirs shapedirs,
// optional hands_componentsl/r hands_meanl/r); `file` names the source in errors. Throws wf::FormatError.
BodyModel body_model_from_arrays(const std::map<std::string, wf::NpyArray>& arrays, const std::string& file,
                                 const BodyModelOptions& options = {});
// Loads an SMPL-X .npz, reading only the keys above (the official file's pickled entries are never touched).
BodyModel load_body_model(const std::string& npz_path, const BodyModelOptions& options = {});

// The state an SMPL-X nn.Module holds besides its buffers, which the release's checkpoints carry under
// smpl.model.* and its ModelLoader.load_checkpoint copies into the body that its guidance evaluates (the
// release's utils/smplx/body_models.py SMPLX: use_pca=True, num_pca_comps=6, flat_hand_mean=False; its forward
// takes every pose the caller does not give from these parameters: full_pose = [given | jaw, leye, reye,
// left_hand_pose·left_hand_components, right_hand_pose·right_hand_components] + pose_mean, and the shape blend
// adds expr_dirs·expression). Every field may be empty: then the model keeps its own value.
struct SmplxModuleState {
  // (n) PCA coefficients with (n, 45) components (use_pca=True, the release: n = 6), or without components 45
  // axis-angles (use_pca=False, as smplx registers no components then).
  std::vector<float> left_hand_pose, right_hand_pose;
  std::vector<float> left_hand_components, right_hand_components;
  std::vector<float> pose_mean;                       // (55·3); empty: the body file's hands_mean
  std::vector<float> jaw_pose, leye_pose, reye_pose;  // (3) each; empty: zero
  std::vector<float> expression;                      // (E); empty: zero
  std::vector<float> expr_dirs;                       // (V, 3, E), needed for a non-zero expression
  bool empty() const;
};
// What apply_smplx_module_state made the defaults (for logs and the outputs' metadata).
struct AppliedModuleState {
  std::string summary;              // e.g. "jaw_pose, left_hand_pose (6 PCA coefficients), ..."
  std::vector<float> default_pose;  // (33·3) axis-angles of joints 22..54 (jaw, eyes, hands), pose_mean included
  std::vector<float> expression;    // (E) folded into the template, or empty
};
// Makes the state the defaults of what a forward's caller does not give: joints 22..54 take
// batch_rodrigues(pose + pose_mean), and a non-zero expression moves the template (v_template += expr_dirs·ψ, its
// joint regression recomputed). Throws std::invalid_argument, leaving the model untouched, when the state does
// not fit it (not the 55-joint tree, sizes that disagree, a pose_mean that is not zero on joints 0..21).
AppliedModuleState apply_smplx_module_state(BodyModel& model, const SmplxModuleState& state);

// A keypoint regressor over the vertices (e.g. the release's Halpe-26, (26, V)) and the vertex subset it
// touches, so that keypoints can be computed by skinning only those vertices.
struct KeypointPlan {
  SparseRows regressor;            // (K, V)
  std::vector<int32_t> vertices;   // (S) sorted distinct vertices with a non-zero weight
  std::vector<int32_t> local_col;  // (nnz) position in `vertices` of each regressor entry
  int num_keypoints() const { return regressor.rows; }
};
KeypointPlan make_keypoint_plan(const BodyModel& model, SparseRows regressor);
// A (K, V) float32/float64 .npy (e.g. J_regressor_halpe_smplx.npy); V must equal the model's vertex count.
SparseRows load_keypoint_regressor(const std::string& npy_path, int num_vertices);
// The Halpe-26 regressor's file: `regressor_npy`, or, when that is empty, J_regressor_halpe_smplx.npy beside
// `body_npz` (the release's file and place).
std::string halpe_regressor_path(const std::string& body_npz, const std::string& regressor_npy);
// The Halpe-26 plan of `model` from halpe_regressor_path(). Throws wf::FormatError when the file is missing or has
// not 26 rows.
KeypointPlan load_halpe_plan(const BodyModel& model, const std::string& body_npz, const std::string& regressor_npy);

// What a forward computes. Vertices imply full skinning; otherwise keypoints skin only the plan's vertices.
struct BodyRequest {
  bool vertices = false;
  const KeypointPlan* keypoints = nullptr;
};

// Plain forward (no tape).
//   rotations: (N, Jr, 9) row-major local rotation matrices of joints 0..Jr−1 (joints ≥ Jr take the defaults)
//   betas:     (N, nb) with nb ≤ num_betas, or empty for zeros;  transl: (N, 3), or empty for zeros.
struct BodyOutputs {
  Tensor joints;     // (N, J, 3)
  Tensor keypoints;  // (N, K, 3) if requested
  Tensor vertices;   // (N, V, 3) if requested
};
BodyOutputs body_forward(const BodyModel& model, const Tensor& rotations, const Tensor& betas, const Tensor& transl,
                         const BodyRequest& request);

// The fused tape op. betas/transl may be invalid Vars (zeros). Outputs that were not requested are invalid.
// One backward pass serves all outputs that were reached (they are views of one packed node).
struct BodyVars {
  Var joints, keypoints, vertices;
};
BodyVars body_forward(Tape& tape, const BodyModel& model, Var rotations, Var betas, Var transl,
                      const BodyRequest& request);

}  // namespace stacom::body
