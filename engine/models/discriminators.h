// engine/models/discriminators.h — the release's two motion discriminators (model/amp_discriminator.py,
// docs/RELEASE_NETWORKS.md §4; PyTorch reference tools/reference/release_models.py AMPDiscriminator and
// InteractionAMPDiscriminator) and the realism score the paper's prior guidance raises (docs/ARCHITECTURE.md §5):
//
//   AMPDiscriminator (body):  21 rotation matrices (SMPL joints 1..21, row-major) → 21 per-joint logits + 1
//     global logit; score s = Σ_j w_j·logit_j / Σ_j w_j with the AMPTrainer weights (16 × 1, 4 × 1.5, 2, 1;
//     Σ = 25).
//   InteractionAMPDiscriminator: the 404-d pair feature of one frame → one logit; s = that logit.
//   Both: log D = log σ(s) = min(s, 0) − log1p(e^−|s|) (stable for any s), ∂ log D/∂s = σ(−s).
//
// Each model offers the fused float path (GEMMs through kernels/ops/linear.h, the backward written by hand
// beside the forward) and a naive reference templated on the scalar type (float or double) for the gradient
// checks. Rows are independent: row n's gradient is ∂ log D_n/∂ input_n.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/models/velocity_transformer.h"  // TensorSource
#include "kernels/arena.h"
#include "kernels/tensor.h"
#include "weights_format/manifest.h"

namespace stacom::models {

inline constexpr const char* kBodyDiscArchitecture = "stacom-release-body-discriminator";
inline constexpr const char* kInteractionDiscArchitecture = "stacom-release-interaction-discriminator";
inline constexpr int kBodyDiscJoints = 21;  // SMPL joints 1..21 (the root and joints 22/23 are not seen)
inline constexpr int kRotationEntries = 9;  // one row-major 3×3 matrix
inline constexpr int kInteractionPersonDim = kBodyDiscJoints * kRotationEntries + 10 + 3;  // 189 + betas + transl
inline constexpr int kInteractionFeatureDim = 2 * kInteractionPersonDim;                   // 404

struct BodyDiscConfig {
  int num_joints = kBodyDiscJoints;
  int channels = 32;      // D_conv1 / D_conv2 width
  int hidden_dim = 1024;  // D_alljoints_fc1 / fc2 width
  // AMPTrainer.joint_weights: 16 ones, 1.5 at 16..19, 2.0 at 20, 1.0 at 21 (num_joints + 1 entries).
  std::vector<float> joint_weights = release_joint_weights();

  static std::vector<float> release_joint_weights();
  static BodyDiscConfig full();     // the release: 32 channels, 1024 hidden
  static BodyDiscConfig reduced();  // release_models.REDUCED_BODY_DISC: 8 channels, 64 hidden
  // From a manifest's "config"; missing keys keep the release's values; bad values throw wf::FormatError.
  static BodyDiscConfig from_json(const nlohmann::json& config, const std::string& file);
};

struct InteractionDiscConfig {
  int input_dim = kInteractionFeatureDim;
  int hidden1 = 512;
  int hidden2 = 256;
  float negative_slope = 0.2f;  // LeakyReLU

  static InteractionDiscConfig full();     // the release: 404 → 512 → 256 → 1
  static InteractionDiscConfig reduced();  // release_models.REDUCED_INTERACTION_DISC: 404 → 64 → 32 → 1
  static InteractionDiscConfig from_json(const nlohmann::json& config, const std::string& file);
};

// Every state_dict tensor in state_dict order with its exact shape (D_conv1.weight is (C, 9, 1, 1)).
std::vector<wf::TensorSpec> body_disc_tensor_specs(const BodyDiscConfig& cfg);
std::vector<wf::TensorSpec> interaction_disc_tensor_specs(const InteractionDiscConfig& cfg);

// What evaluate() returns for N inputs.
struct DiscOutput {
  Tensor logits;  // body (N, 22), interaction (N, 1)
  Tensor score;   // (N)  s
  Tensor log_d;   // (N)  log σ(s)
  Tensor grad;    // ∂ log D_n/∂ input_n in the input's shape; empty unless asked for
};

class AMPDiscriminator {
 public:
  // Validates the architecture name and every tensor (the first mismatch is named in the wf::FormatError).
  static AMPDiscriminator load(const wf::WeightsFile& file);
  static AMPDiscriminator load(const std::string& path);
  AMPDiscriminator(const BodyDiscConfig& cfg, const TensorSource& source);

  const BodyDiscConfig& config() const { return cfg_; }
  const Tensor& param(const std::string& name) const;  // throws std::out_of_range if unknown

  // rotmats (N, 21, 3, 3), (N, 21, 9) or (N, 189), N ≥ 1.
  DiscOutput evaluate(const Tensor& rotmats, bool with_grad) const;

  // The fused path on raw rows: rot (n, 21·9) → log_d (n); grad (n, 21·9) receives ∂ log D_n/∂ rot_n
  // (overwritten) when not null; logits (n, 22) and score (n) when not null. Temporaries from `scratch`
  // (reset by this call).
  void log_d_grad(const float* rot, int64_t n, float* log_d, float* grad, Arena& scratch, float* logits = nullptr,
                  float* score = nullptr) const;

  // Naive reference in T (float, double): the same outputs, every weight widened to T, plain loops.
  template <class T>
  void log_d_grad_ref(const T* rot, int64_t n, T* log_d, T* grad, T* logits = nullptr) const;

 private:
  BodyDiscConfig cfg_;
  float weight_sum_ = 0.f;                // Σ joint_weights, in float as torch sums it
  std::map<std::string, Tensor> params_;  // state_dict key → tensor (contiguous, owned)
  Tensor pose_out_w_;                     // (21, C) the 21 pose_out.j.weight rows stacked
  Tensor pose_out_b_;                     // (21)
};

class InteractionAMPDiscriminator {
 public:
  static InteractionAMPDiscriminator load(const wf::WeightsFile& file);
  static InteractionAMPDiscriminator load(const std::string& path);
  InteractionAMPDiscriminator(const InteractionDiscConfig& cfg, const TensorSource& source);

  const InteractionDiscConfig& config() const { return cfg_; }
  const Tensor& param(const std::string& name) const;

  // features (N, input_dim), N ≥ 1.
  DiscOutput evaluate(const Tensor& features, bool with_grad) const;

  // features (n, input_dim) → log_d (n); grad (n, input_dim) overwritten when not null; logit (n) when not null.
  void log_d_grad(const float* features, int64_t n, float* log_d, float* grad, Arena& scratch,
                  float* logit = nullptr) const;

  template <class T>
  void log_d_grad_ref(const T* features, int64_t n, T* log_d, T* grad, T* logit = nullptr) const;

 private:
  InteractionDiscConfig cfg_;
  std::map<std::string, Tensor> params_;
};

}  // namespace stacom::models
