// engine/sampling/sampler.h — the release's guided flow sampler (`sample_with_condition`,
// docs/RELEASE_NETWORKS.md §1.5; PyTorch reference tools/reference/release_models.py guided_sample):
// K Euler steps x_{k+1} = x_k + s·v·dt with t_k = float32(k)·float32(1/K), where v is the network velocity minus
// 200·mask⊙∂L_c/∂x_k (contact) minus 400·k/K·∂L_s/∂x_k for 0 < k < K−2 (smoothness), both gradients w.r.t. the
// current state. A stage hook runs after the update at k = K−2 (the release's physics slot).
// Optionally (paper mode, off for release weights) the discriminator prior: v += η·∂L_p/∂x_k at every step
// (engine/sampling/prior_guidance.h; the sign and the combination as release_models.guidance_step).
// Optionally (GuidanceTarget::PredictedClean, the reference's guidance_target="x1_hat") every guidance loss is
// evaluated on the predicted clean sample x̂₁ = x_k + (1 − t_k)·f(x_k) and differentiated w.r.t. x_k through the
// network: ∂L(x̂₁)/∂x_k = g + (∂f/∂x)ᵀ·((1 − t_k)·g) with g = ∂L/∂x̂₁ (the contact mask applies to the sum).
//
// The network is passed as a function so that the sampler does not depend on one model class: the velocity
// transformer's velocity(window, x, t, out, arena) fits it directly.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "engine/body/body_model.h"
#include "engine/features/features.h"
#include "engine/geometry/mesh.h"
#include "engine/random.h"
#include "engine/sampling/guidance.h"
#include "engine/sampling/prior_guidance.h"
#include "engine/sampling/velocity_vjp.h"
#include "kernels/tensor.h"

namespace stacom::models {
struct VelocityConfig;
}

namespace stacom::sampling {

// v = f(x, t): x (S, T, 2, 235) normalised → v (S, T, 2, 235) (v is resized by the callee if needed).
using VelocityFn = std::function<void(const Tensor& x, float t, Tensor& v)>;

// Where the guidance losses are evaluated: the current state x_k (the release) or x̂₁ = x_k + (1 − t_k)·f(x_k).
enum class GuidanceTarget { State, PredictedClean };

struct SamplerOptions {
  int steps = 30;                 // K (the manifest's config.sampler.steps; release 30, the paper 10)
  float contact_weight = 200.0f;  // release: v −= 200 · mask ⊙ ∂L_c/∂x_k
  float smooth_weight = 400.0f;   // release: v −= 400·k/K · ∂L_s/∂x_k for k < K−2
  float integration_strength = 1.0f;
  float prior_weight = 0.0f;  // paper η: v += η·∂L_p/∂x_k at every step (0 = off, as for release weights)
  GuidanceTarget guidance_target = GuidanceTarget::State;  // PredictedClean needs GuidanceContext::velocity_vjp
  features::HandOrder hand_order = features::HandOrder::Storage;
  // Smoothness over the frame pairs that GuidanceContext::frame_valid marks valid only (the pipeline's
  // GenerateOptions::mask_padded_frames); false: over every pair, as the release (its `valid` is all ones,
  // padding included).
  bool mask_padded_frames = false;
  bool record_steps = false;  // keep x_steps / v_steps / guidance gradients (dumps, tests)
};

// Frames held to known clean values while sampling (a long trajectory's window, held to the previous window's
// result over their overlap). After every Euler step (and after the stage hook) each frame t with weight
// w_t > 0 becomes w_t·((1 − t_{k+1})·x0 + t_{k+1}·target) + (1 − w_t)·x: the target on the flow's path at the
// same noise level, x0 being this run's own noise. After the last step the target is taken as it is, so a frame
// with w_t = 1 ends exactly at the target.
struct HeldFrames {
  Tensor target;              // (S, T, 2, 235) normalised; rows of frames with weight 0 are not read
  std::vector<float> weight;  // (T,) in [0, 1]; 0 = free
};

// What guidance needs besides the state. body/halpe may be null: then contact guidance is off.
struct GuidanceContext {
  const body::BodyModel* body = nullptr;
  const body::KeypointPlan* halpe = nullptr;
  const Tensor* mean = nullptr;            // (235,) global_mean
  const Tensor* std = nullptr;             // (235,) global_std
  const Tensor* contact_points = nullptr;  // (T, 2, 2, 3)
  const Tensor* contact_valid = nullptr;   // (T, 2, 2)
  std::vector<uint8_t> frame_valid;        // (T,) or empty: the prior's frame weights (and the smoothness mask
                                           // with SamplerOptions::mask_padded_frames)
  // The discriminator prior's models; both null = prior guidance off whatever prior_weight says.
  const models::AMPDiscriminator* body_disc = nullptr;
  const models::InteractionAMPDiscriminator* interaction_disc = nullptr;
  // The network linearised at (x, t) (velocity_vjp.h): required by GuidanceTarget::PredictedClean, which then
  // takes the network velocity from it instead of the VelocityFn.
  VelocityVjpFn velocity_vjp = {};  // (an initialiser, so that aggregate initialisations may leave it out)
};

// What a stage hook receives besides the state: the step, the generation's identity and its object.
struct StageInput {
  int step = 0, steps = 0;                         // k (= K−2) and K; the sampler fills them
  uint64_t seed = 0;                               // the generation's noise seed
  int64_t first_sample = 0;                        // row s of the state is sample first_sample + s of the request
  const Tensor* obj_pose = nullptr;                // (T, 4, 4) world-from-object, or null
  const geometry::TriMesh* object_mesh = nullptr;  // object frame, or null
  const GuidanceContext* context = nullptr;  // body, normalisation, contacts, frame validity; the sampler fills it
};
// What a stage did: whether it changed the state, and lines for the log (warnings also go to the record).
struct StageResult {
  std::string name;  // "identity", "physics (…)", …
  bool changed = false;
  std::vector<std::string> log;
  std::vector<std::string> warnings;
};
// Runs after the update at step k = K−2 on the normalised state x (S, T, 2, 235), in place.
using StageHook = std::function<StageResult(const StageInput& input, Tensor& x)>;

// The people of a normalised state as a stage sees them: de-normalised with the context's statistics and
// decoded, people[s][p] for sample row s and person p.
std::vector<std::vector<features::PersonParams>> decode_state(const StageInput& input, const Tensor& x);

// The sampling defaults that come with the weights (VelocityConfig::sampler, from the manifest's config.sampler):
// steps K, integration strength, contact and smoothness weights, guidance target; the rest as SamplerOptions{}.
SamplerOptions defaults_for(const models::VelocityConfig& config);

struct SampleResult {
  Tensor out;                         // (S, T, 2, 235) DE-normalised final state
  Tensor final_normalised;            // (S, T, 2, 235)
  std::vector<Tensor> x_steps;        // K+1 normalised states (record_steps)
  std::vector<Tensor> v_steps;        // K raw network velocities (record_steps)
  std::vector<Tensor> contact_grads;  // K masked contact gradients, empty Tensor when off (record_steps)
  std::vector<Tensor> smooth_grads;   // K smoothness gradients, empty Tensor when its weight is 0 (record_steps)
  std::vector<Tensor> prior_grads;    // K ∂L_p/∂x_k (unweighted), empty Tensor when the prior is off (record_steps)
  std::vector<StageResult> stages;    // what each stage hook did, in order
  std::vector<std::string> log;       // one line per notable event (the stage hooks' lines and warnings)
};

// t_k = float32(k)·float32(1/K), as torch computes ones(B)·k·dt in float32.
float flow_time(int k, int steps);
// 400·k/K for k < K−2, else 0; computed in double as the release's Python does.
double smooth_weight_at(int k, const SamplerOptions& options);

// One step's guided velocity at x: returns v_network − contact − smooth + η·prior; the parts go to the optional
// outputs.
Tensor guided_velocity(const VelocityFn& velocity, const Tensor& x, int k, const GuidanceContext& context,
                       const SamplerOptions& options, Tensor* v_network = nullptr, Tensor* contact_grad = nullptr,
                       Tensor* smooth_grad = nullptr, Tensor* prior_grad = nullptr);

// The identity stage hook: leaves the state as it is and says so.
StageHook identity_stage_hook();

// Applies the hold at flow time t to x (S, T, 2, 235) with noise x0; `exact` takes the target itself.
void apply_held_frames(const HeldFrames& held, const Tensor& x0, float t, bool exact, Tensor& x);

// The full run from x0 (S, T, 2, 235) normalised. hook empty = identity_stage_hook(); `stage` carries the
// generation's identity and object to the hook (step, steps and context are filled in here); `held` (may be
// null) holds frames as HeldFrames says.
SampleResult guided_sample(const VelocityFn& velocity, const Tensor& x0, const GuidanceContext& context,
                           const SamplerOptions& options, const StageHook& hook = {}, StageInput stage = {},
                           const HeldFrames* held = nullptr);

// Seeded standard-normal noise (S, T, 2, 235) from engine/random.h; sample s uses stream s + stream_offset, so
// sample i of a batch equals the same seed run alone (a long trajectory's window w > 0 offsets by w·2³²).
Tensor make_noise(uint64_t seed, int64_t samples, int64_t frames, uint64_t stream_offset = 0);

}  // namespace stacom::sampling
