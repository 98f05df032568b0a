// engine/pipeline/stages.h — the generation pipeline as typed stages (docs/ARCHITECTURE.md §1). Engine::generate
// runs them in this order; each can be called and tested alone:
//   resolve_request (object_input.h) → overrides_from_injection → object_features → hand_contacts →
//   setup_sampling → run_sampler → decode_generation → generation_record (→ write_intermediates for --dump).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/body/body_model.h"
#include "engine/features/features.h"
#include "engine/models/contact_regressor.h"
#include "engine/models/discriminators.h"
#include "engine/models/velocity_transformer.h"
#include "engine/pipeline/inject_dump.h"
#include "engine/pipeline/object_input.h"
#include "engine/sampling/sampler.h"
#include "engine/stacom.h"

namespace stacom::pipeline {

// What Engine::load made: the networks, their BPS bases, the body and what was used.
struct Models {
  std::optional<models::VelocityTransformer> velocity;
  std::optional<models::ContactRegressor> contact;
  std::optional<models::AMPDiscriminator> body_disc;
  std::optional<models::InteractionAMPDiscriminator> interaction_disc;
  Tensor motion_basis, contact_basis;  // (B, 3) each
  std::unique_ptr<body::BodyModel> owned_body;
  std::unique_ptr<body::KeypointPlan> owned_halpe;
  const body::BodyModel* body = nullptr;
  const body::KeypointPlan* halpe = nullptr;
  std::optional<body::AppliedModuleState> body_state;    // the motion weights' smpl.model.* made the body's defaults
  nlohmann::json motion_provenance, contact_provenance;  // the manifests' provenance objects
  bool untrained = false;                                // any network runs random test weights
  std::vector<std::string> description;                  // one line per model used
};
// Loads and validates every model of `options` (model_loading.cpp); empty paths take the embedded defaults.
Models load_models(const EngineOptions& options);

// Called with each line a stage logs, in order.
using LogFn = std::function<void(const std::string&)>;
using ProgressFn = std::function<void(const Progress& progress)>;

// Values given instead of computed (`--inject`); an empty tensor means "compute it".
struct Overrides {
  Tensor surface_points, surface_normals;  // (N, 3) object frame, together
  Tensor affordance;                       // (N,)
  Tensor bps_contact, bps_motion;          // (B,) each (an injected `bps` fills both)
  Tensor contact_points, contact_valid;    // (T, 2, 2, 3) and (T, 2, 2), together
  Tensor x0;                               // (S, T, 2, 235) normalised noise
  Tensor probe_x;                          // (T, 2, 235), with probe_t: one extra velocity for the dump
  float probe_t = 0.f;
};
// The --inject file's arrays checked against each other, the object and the models, as overrides (`path` names
// the file in errors). The one place where --inject enters the pipeline. Throws InputError.
Overrides overrides_from_injection(const Injection& inject, const std::string& path, const Models& models,
                                   const ObjectInput& object, const Request& request);

// Object features: the window, the contact model's surface samples and affordance, the two BPS vectors.
struct ObjectFeatures {
  features::ObjectWindow window;   // repaired poses (T, 4, 4), padded with zeros, and valid (T,)
  Tensor net_pose;                 // (T, 4, 4) the matrices as given, padded like the window: what the networks read
  int64_t source_frames = 0;       // frames of the input trajectory
  int64_t real_frames = 0;         // of those inside the window
  Tensor points, normals;          // (N, 3) object-frame surface samples of the contact model
  Tensor affordance;               // (N,) per sample
  Tensor bps_contact, bps_motion;  // (B,) for each network's basis
};
ObjectFeatures object_features(const Models& models, const ObjectInput& object, const Overrides& overrides,
                               bool mask_padded_frames, const LogFn& log);

// (T, ...) per-frame array → its frames [begin, begin + length) as a new (length, ...) array, zero beyond the source.
Tensor window_frames(const Tensor& source, int64_t length, int64_t begin = 0);

// The hand contacts the motion network is conditioned on and the guidance pulls to.
struct Contacts {
  features::ContactInputs inputs;  // points (T, 2, 2, 3) world, valid (T, 2, 2), normals (T, 2, 2, 3)
  Tensor logits;                   // (T, 2, 2) the regressor's validity logits, or empty
};
Contacts hand_contacts(const Models& models, const ObjectInput& object, const ObjectFeatures& features,
                       const Overrides& overrides, bool mask_padded_frames, const LogFn& log);

// Everything the sampler starts from.
struct SamplingSetup {
  models::VelocityTransformer::Window cond;  // the network's conditioning for this window
  Tensor x0;                                 // (S, T, 2, 235) normalised noise
  sampling::SamplerOptions options;          // K and the guidance weights resolved
};
SamplingSetup setup_sampling(const Models& models, const ObjectFeatures& features, const Contacts& contacts,
                             const Overrides& overrides, const Request& request, const GenerateOptions& options);

// The stage that runs at step K−2 for these options: the identity, or the stability stage
// (engine/stability/stage.h) on the decoded state, written back into the normalised state as the release does
// (the refined frames' pose 6D and transl; then the preset's smoothing of the state's spine, neck, collar,
// shoulder and elbow 6D dims over the valid frames). `progress` sees "physics" steps: frames done of all.
// Throws InputError for physics options that do not resolve.
sampling::StageHook stage_hook_for(const GenerateOptions& options, const ProgressFn& progress = {});

// The guided flow sampler over the setup; `progress` sees one "sampling" step per network evaluation; `mesh`
// reaches the stability stage; `held` (may be null) holds frames to a previous window's result.
sampling::SampleResult run_sampler(const Models& models, const geometry::TriMesh& mesh, const ObjectFeatures& features,
                                   const Contacts& contacts, const SamplingSetup& setup, const GenerateOptions& options,
                                   const ProgressFn& progress, const LogFn& log,
                                   const sampling::HeldFrames* held = nullptr);

// Decoded people → motion arrays: out (S, T, 2, 235) de-normalised → fills motion's global_orient, body_pose,
// betas (mean over the valid frames), transl and joints (the body model's 55 joints with those mean betas),
// and rotations (S, P, T, 22, 9).
void decode_motion(const body::BodyModel& body, const Tensor& out, const std::vector<uint8_t>& frame_valid,
                   output::MotionFile& motion, std::vector<float>& rotations);
// The sampler's result, the window and the contacts as the arrays of a Generation (motion without meta).
void decode_generation(const Models& models, const ObjectFeatures& features, const Contacts& contacts,
                       const sampling::SampleResult& result, Generation& g);
// The same from arrays of any length T: out (S, T, 2, 235) de-normalised, valid (T,), obj_pose (T, 4, 4), contact
// points (T, 2, 2, 3) and probabilities (T, 2, 2) → g.motion (without meta) and g.rotations.
void assemble_generation(const body::BodyModel& body, const Tensor& out, const std::vector<uint8_t>& valid,
                         const Tensor& obj_pose, const Tensor& points, const Tensor& probability, Generation& g);

// The metadata record of motion.npz for this generation (what the stage hooks did from `result`).
output::MotionMeta generation_record(const Models& models, const Request& request, const SamplingSetup& setup,
                                     const ObjectFeatures& features, const GenerateOptions& options,
                                     const sampling::SampleResult& result);

// `--dump`: the intermediates of the run (and the probe velocity the overrides ask for). Throws OutputError.
void write_intermediates(const std::string& path, const Models& models, const Contacts& contacts,
                         const SamplingSetup& setup, sampling::SampleResult& result, const Overrides& overrides);

}  // namespace stacom::pipeline
