// engine/stacom.h — the public C++ API of stacom.cpp: load the models once, generate many sequences, get arrays
// back (and, if wanted, the three output files). The `stacom generate` command is a thin user of this header.
//
//   stacom::Engine engine = stacom::Engine::load({});                 // embedded defaults (see EngineOptions)
//   stacom::ObjectInput object = stacom::load_object({"box.obj", 1.0, "traj.npy"});
//   for (uint64_t seed = 1; seed <= 10; ++seed) {
//     stacom::GenerateOptions options;
//     options.seed = seed;
//     stacom::Generation g = engine.generate(object, options);       // g.motion: the arrays of motion.npz
//     engine.write_outputs(g, object, "out/" + std::to_string(seed)); // motion.npz, scene.glb, preview.png
//   }
//
// Errors are exceptions of the kinds in engine/errors.h (bad input: wf::FormatError or InputError; an output
// that could not be written: OutputError); an Engine is immutable after load() (generate() is const).
// Results depend only on the inputs and the seed, never on the thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "engine/errors.h"
#include "engine/geometry/mesh.h"
#include "engine/output/motion_npz.h"
#include "kernels/tensor.h"

namespace stacom {

// Where the models come from; an empty path takes the embedded default.
struct EngineOptions {
  // Weights folder or .npz of architecture stacom-release-velocity / stacom-release-contact (converted from the
  // release's checkpoints by tools/reference/convert_checkpoint.py, or `stacom make-test-weights`).
  // Empty: the default models this project trained on its procedural data (models/default, embedded in the
  // library; docs/TRAINING.md), reduced sizes; the log names them. Random test weights: `stacom make-test-weights`.
  std::string motion_weights;
  std::string contact_weights;
  // The discriminators for prior guidance (architectures stacom-release-body-discriminator /
  // stacom-release-interaction-discriminator); empty: with the default motion weights, the default discriminators
  // (trained against its samples); with other motion weights, none (prior guidance needs at least one).
  std::string body_disc_weights;
  std::string interaction_disc_weights;
  // SMPL-X .npz (the licensed SMPLX_NEUTRAL.npz). Empty: the synthetic stand-in body (engine/body/synthetic_body.h).
  std::string body_model;
  // (26, V) Halpe keypoint regressor .npy for body_model; empty: J_regressor_halpe_smplx.npy beside body_model.
  std::string halpe_regressor;
};

// One object and its motion, validated. Build it with load_object() or default_object(), or fill it in code.
struct ObjectInput {
  std::string name = "object";
  geometry::TriMesh mesh;  // object frame, metres
  Tensor poses;            // poses: (T, 4, 4) world-from-object, validated (geometry/trajectory.h)
  // given_poses: (T, 4, 4) the matrices as the file gave them, before any re-orthonormalisation: what the
  // networks read (the release feeds its networks the raw matrices); empty: the networks read `poses`. Code that
  // changes `poses` after load_object must change or clear this too (only the shapes are checked).
  Tensor given_poses;
  std::vector<uint8_t> frame_valid;  // frame_valid: (T,) 0 on the release's all-zero padding frames
  Tensor affordance;                 // affordance: (N,) scores per surface sample, or empty: the heuristic
  Tensor contact_points;             // contact_points: (T, 2, 2, 3) world [person][left, right], or empty
  Tensor contact_valid;              // contact_valid: (T, 2, 2) in [0, 1], or empty: the contact model
  std::vector<std::string> notes;    // what was loaded or repaired, one line each (for the log)
};

struct ObjectFiles {
  std::string mesh;  // .obj / .gltf / .glb
  double mesh_scale = 1.0;
  std::string trajectory;  // (T, 4, 4) or (T, 16) .npy / .npz
  std::string affordance;  // .npz with `sampled_scores` (N,), optional
  std::string contacts;    // gt_contact.npz layout (`points` (T,2,2,3), `valid` (T,2,2)), optional
};
// Loads and validates every file (throws wf::FormatError / InputError naming the file and the field).
ObjectInput load_object(const ObjectFiles& files);
// The same with the trajectory in memory (files.trajectory is ignored): poses holds frames·16 values, row-major
// 4×4 world-from-object each, validated as a trajectory file's are.
ObjectInput load_object(const ObjectFiles& files, const double* poses, int64_t frames);
// The embedded default: a procedural 0.60 × 0.35 × 0.45 m box lifted and carried 1.6 m (128 frames),
// engine/pipeline/default_scene.h.
ObjectInput default_object();

// Progress of one generation, for a progress bar: stage names in order "geometry", "contacts", "sampling",
// "decoding"; step/steps count the Euler steps of "sampling" and the frames of "physics" (the stability stage,
// inside sampling), 0/0 for the other stages.
struct Progress {
  std::string stage;
  int step = 0, steps = 0;
  std::string detail = {};  // e.g. "850 rollouts/s" (the physics stage), or empty
};

// The stability stage (docs/STABILITY.md, engine/stability/stage.h): a preset and what to change of it.
struct PhysicsOptions {
  std::string preset;              // "" off; "release" or "paper"
  int generations = 0;             // CMA-ES generations per frame; 0: the preset's (20)
  int population = 0;              // rollouts per generation; 0: the preset's (12)
  double sigma = 0;                // CMA-ES σ₀; 0: the preset's (0.3)
  int frame_stride = 0;            // every n-th contact frame; 0: the preset's (3)
  double smoothing_sigma = -1;     // frames; < 0: the preset's (release 2, paper 0)
  double object_mass = 5.0;        // kg
  std::string root = "kinematic";  // or "residual": free roots held by a residual root force (2e4 N/m, 2e3 N·s/m)
  std::string collision = "hull";  // or "trimesh": the object's collision shape in the simulation
  std::string write_back = "simulated";  // or "targets": what a refined frame takes (engine/stability/stage.h)
  bool spread = false;                   // the frames between refined ones take their corrections interpolated
  int threads = 0;                       // 0: OpenMP's default
  std::vector<std::pair<std::string, double>> weights;  // cost weights by name, over the preset's
};

struct GenerateOptions {
  uint64_t seed = 1;  // the noise x0 (sample i uses stream i: sample i of a batch = the same seed alone)
  int samples = 1;    // S samples of the same input
  int steps = 0;      // Euler steps K; 0 = the motion weights' manifest (the release: 30)
  // Guidance weights (docs/ARCHITECTURE.md §3); negative = the manifest's value (release 200 / 400 / 0: the prior, the
  // paper's η, is off for release weights; > 0 needs discriminator weights); 0 = off.
  float contact_guidance = -1.f;
  float smooth_guidance = -1.f;
  float prior_guidance = -1.f;
  bool release_hand_order = false;  // guidance pulls Halpe 10 (right wrist) to slot 0, as the release does
  // Padded (all-zero, invalid) frames get zero contact validity in the conditioning and the contact loss and are
  // left out of the smoothness term. Off: they are conditioned and guided by those terms like real frames, as the
  // release does. (The discriminator prior, the paper's term, weights padded frames 0 either way.)
  bool mask_padded_frames = false;
  // A trajectory longer than 128 frames is generated whole, as overlapping 128-frame windows (docs/ARCHITECTURE.md
  // §5): each window after the first is held to the previous one's result over their overlap while it is sampled,
  // the first half of the overlap exactly, the second half with a weight that falls to 0 (the blend).
  int window_overlap = 32;         // frames, 2..112
  bool first_window_only = false;  // the release's behaviour: only the first 128 frames, the rest is dropped
  PhysicsOptions physics;  // the stability stage at step K−2 (off unless a preset is named); per window
  std::string inject;      // .npz of inputs to use instead of sampling them (pipeline/inject_dump.h)
  std::string dump;        // .npz to write intermediates to
  std::function<void(const Progress&)> progress;  // called from the generating thread; may be empty
  std::function<void(const std::string&)> log;    // each line of Generation::log as it happens; may be empty
};

struct Generation {
  output::MotionFile motion;     // every array of motion.npz (README: motion.npz); meta_json = meta serialised
  output::MotionMeta meta;       // the record motion.npz's meta_json holds, as fields
  std::vector<float> rotations;  // rotations: (S, P, T, 22, 9) local joint rotation matrices (row-major)
  int64_t real_frames = 0;       // frames of the input in the outputs (the rest is padding)
  std::vector<std::string> log;  // what was used and what happened, one line each
};

class Engine {
 public:
  // Loads and validates the models once (throws on bad weights / body files).
  static Engine load(const EngineOptions& options);
  Engine(Engine&&) noexcept;
  Engine& operator=(Engine&&) noexcept;
  ~Engine();

  // The object's whole trajectory. Up to 128 frames: one window (shorter ones are padded with all-zero poses, as
  // the release does, and the padding is marked invalid in the outputs). Longer: overlapping windows
  // (GenerateOptions::window_overlap), at a cost linear in the length and a working set of one window; or, with
  // first_window_only, the first 128 frames only, as the release does (the log says so). --inject and --dump work
  // on one window and need a trajectory of at most 128 frames or first_window_only.
  Generation generate(const ObjectInput& object, const GenerateOptions& options) const;

  // Writes motion.npz, scene.glb and preview.png into `folder` (created if needed): every file is completed
  // under a temporary name first and all are renamed into place only when all three are written, so a failure
  // leaves none of them behind. Throws OutputError.
  void write_outputs(const Generation& generation, const ObjectInput& object, const std::string& folder) const;

  // What load() used (weights files or the defaults, body model), one line each.
  const std::vector<std::string>& description() const;

 private:
  struct Impl;
  explicit Engine(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace stacom
