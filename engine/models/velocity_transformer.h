// engine/models/velocity_transformer.h — the release's flow-matching velocity network
// (InterhumanFlow_BPS_DualDisc, docs/RELEASE_NETWORKS.md §1.1–1.4; PyTorch reference:
// tools/reference/release_models.py VelocityTransformer).
//
// Window-based API: the conditioning of one window (object pose, BPS, contact points) is computed once
// with condition(); the velocity v = f(x, t) is then evaluated many times (every Euler step, every
// sample) with velocity(). Everything that depends only on the window (cond, object tokens, the
// per-frame feature embedding) is cached in the
// Window; everything that depends only on (window, t) — the AdaLN modulations of every block and the
// object tokens' OCA keys/values (the OCA xf_norm is modulated by the t-dependent embedding) — is
// computed once per call and shared by all samples and both persons.
//
// Shapes (P = 2 persons, the release's only case; S ≥ 1 samples; T frames; F = 235 features):
//   x, v      (S, T, P, F)   normalised state / velocity (the release's layout (b, t, agent, feature))
//   obj_pose  (T, 4, 4)      object pose per frame (world)
//   obj_bps   (bps_dim) or (T, bps_dim)
//   contact_points (T, 2, 2, 3), contact_valid (T, 2, 2) probabilities, contact_normals (T, 2, 2, 3) or empty
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/features/motion_layout.h"
#include "engine/models/weights_spec.h"  // TensorSource
#include "kernels/arena.h"
#include "kernels/tape.h"
#include "kernels/tensor.h"
#include "weights_format/manifest.h"

namespace stacom::models {

using features::kFeatureDim;  // 144 pose6d + 10 betas + 3 transl + 78 Halpe (motion_layout.h)
using features::kPersons;
inline constexpr const char* kVelocityArchitecture = "stacom-release-velocity";

struct VelocityConfig {
  int d_model = 512;
  int num_heads = 8;
  int num_layers = 8;
  int ff_size = 1024;
  int cond_dim = 256;
  int time_fourier_dim = 256;
  int bps_dim = 1024;
  int max_len = 5000;
  float layer_norm_eps = 1e-5f;  // affine LayerNorms (project, heads, object_feature_proj)
  float adaln_eps = 1e-6f;       // AdaLN's non-affine LayerNorm

  // The sampling defaults that come with the weights: the manifest's config.sampler object as
  // tools/reference/convert_checkpoint.py writes it (SAMPLER_CONFIG). Missing keys keep the release's values;
  // sampling::defaults_for(config) turns them into SamplerOptions.
  struct SamplerDefaults {
    int steps = 30;                            // "steps": K Euler steps (release 30, the paper 10)
    float integration_strength = 1.0f;         // "integration_strength"
    float contact_guidance = 200.0f;           // "contact_guidance"
    float smooth_guidance = 400.0f;            // "smooth_guidance"
    bool guidance_on_predicted_clean = false;  // "guidance_wrt": "x_k" (release) or "x1_hat"
    float prior_guidance = 0.0f;               // "prior_guidance": the paper's η (0 = off, as for release weights)
  };
  SamplerDefaults sampler;

  static VelocityConfig full();     // the release: 512 / 8 heads / 8 blocks / 1024
  static VelocityConfig reduced();  // release_models.REDUCED_VELOCITY: 64 / 4 / 2 / 128, cond 32, fourier 32
  // From a manifest's "config" object; missing keys keep the release defaults, bad values throw
  // wf::FormatError naming the field.
  static VelocityConfig from_json(const nlohmann::json& config, const std::string& file);
};

// Every tensor of the release's state_dict for `cfg`, in state_dict order, with its exact shape
// (parameters and the buffers global_mean, global_std, sequence_pos_encoder.pe).
std::vector<wf::TensorSpec> velocity_tensor_specs(const VelocityConfig& cfg);

class VelocityTransformer {
 public:
  // Conditioning of one window; produced by condition(), read-only afterwards.
  struct Window {
    int64_t frames = 0;
    Tensor cond;         // (T, cond_dim)  cond_fusion output (§1.3)
    Tensor obj_tokens;   // (T, d)         object_feature_proj output
    Tensor obj_pose;     // (T, 4, 4)      copy of the input (object-in-root-frame feature, §1.4.2)
    Tensor feature_emb;  // (T, d)         feature_embed(cond): the time-independent part of the AdaLN input
  };

  // Loads and validates every tensor (names and shapes exactly the release's; the first mismatch is
  // named in the wf::FormatError). The configuration comes from the manifest's "config".
  static VelocityTransformer load(const wf::WeightsFile& file);
  static VelocityTransformer load(const std::string& path);
  // From any tensor source (the test models use the test-weight generator).
  VelocityTransformer(const VelocityConfig& cfg, const TensorSource& source);

  const VelocityConfig& config() const { return cfg_; }
  const Tensor& global_mean() const;                   // (235,)
  const Tensor& global_std() const;                    // (235,)
  const Tensor& param(const std::string& name) const;  // any state_dict tensor; throws if unknown

  // §1.3: conditioning, once per window. contact_normals may be empty (zeros, as the release's demo).
  Window condition(const Tensor& obj_pose, const Tensor& obj_bps, const Tensor& contact_points,
                   const Tensor& contact_valid, const Tensor& contact_normals = Tensor()) const;

  // time_mlp(t): (d,)
  Tensor time_embedding(float t) const;

  // §1.4: one evaluation for all S samples. x (S, T, 2, 235) normalised → out (S, T, 2, 235) normalised.
  // Intermediate buffers come from `scratch` (reset by this call); no other allocation per call once the
  // arena has grown to its high-water mark.
  void velocity(const Window& w, const Tensor& x, float t, Tensor& out, Arena& scratch) const;
  Tensor velocity(const Window& w, const Tensor& x, float t) const;  // convenience: own arena and output

  // §1.4 on the tape (defined in velocity_tape.cpp): x a Var (S, T, 2, 235) normalised → the velocity Var
  // (S, T, 2, 235), so that the gradient of any function of f(x) reaches x (guidance on the predicted clean
  // sample x̂₁ = x + (1 − t)·f(x), docs/ARCHITECTURE.md §6). The window's conditioning, the time embedding and the AdaLN
  // modulations are constants (no gradient flows into them). Every buffer comes from tape.arena(): the
  // returned Var and its gradients are valid until that arena is reset.
  Var velocity_tape(Tape& tape, const Window& w, Var x, float t) const;

  // Intermediates for parity tests: the token embedding (S, T, 2, d) and each block's output.
  struct Trace {
    Tensor rel;                  // (S, T, 2, 3)  object in each person's root frame
    Tensor tokens;               // (S, T, 2, d)  motion_embed + positional encoding
    std::vector<Tensor> blocks;  // per block: (S, T, 2, d)
  };
  Tensor velocity_traced(const Window& w, const Tensor& x, float t, Trace* trace) const;

 private:
  VelocityConfig cfg_;
  std::map<std::string, Tensor> params_;  // state_dict key → tensor (contiguous, owned)
  // The fused path's weights, packed once at construction for the GEMM micro-kernel (every Linear,
  // each block's AdaLN modulation layers, the four heads folded into one); defined in
  // velocity_packing.h. Immutable; copies of the network share it.
  struct Packed;
  std::shared_ptr<const Packed> packed_;
  const Tensor& p(const std::string& name) const { return param(name); }
  // The fused forward (velocity_fused_forward.cpp): out gets (S, T, 2, 235) (reused when it already has
  // that shape); every temporary from `arena`; trace (optional) receives the intermediates.
  void run(const Window& w, const Tensor& x, float t, Tensor& out, Arena& arena, Trace* trace) const;
};

}  // namespace stacom::models
