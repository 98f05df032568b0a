// tools/cli/generate.cpp — `stacom generate`: two people carrying an object along its trajectory, written to
// --output-dir as motion.npz, scene.glb and preview.png. A thin user of engine/stacom.h: it parses the flags
// (named as the release's demo names them where the release has them), checks what can be checked before the
// slow part (files exist and have a known extension, the output folder is writable), runs the engine and
// reports. With no arguments it runs the embedded default (procedural box, lift-and-carry, synthetic body, the
// default models this project trained on procedural data, models/default) and says so.
//
// Errors: bad input → wf::FormatError / InputError (exit 3), output → OutputError (exit 4), anything else is
// rethrown as InternalError (exit 5); main.cpp prints the one-line message.
#include <omp.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/stacom.h"
#include "tools/cli/commands.h"
#include "tools/cli/input_checks.h"
#include "tools/cli/physics_options.h"
#include "tools/cli/progress.h"
#include "weights_format/npy.h"

namespace stacom::cli {

namespace fs = std::filesystem;

namespace {

struct GenerateArgs {
  ObjectFiles files;
  EngineOptions engine;
  GenerateOptions gen;
  PhysicsArgs physics;
  std::string contacts = "model";
  std::string output_dir = "stacom-output";
  int threads = 0;
  bool quiet = false, json = false;
};

void run_generate(GenerateArgs& a) {
  const bool terminal = ::isatty(::fileno(stderr)) == 1;
  ProgressReporter reporter(terminal, a.quiet);
  a.gen.progress = [&reporter](const Progress& p) { reporter.update(p); };
  a.gen.log = [&reporter](const std::string& line) { reporter.log(line); };

  // --- what can be checked quickly -------------------------------------------------------------------------
  a.gen.physics = physics_options(a.physics);
  if (a.contacts == "file" && a.files.contacts.empty()) throw InputError("--contacts file needs --contacts-file FILE");
  if (a.contacts == "model" && !a.files.contacts.empty())
    throw InputError("--contacts-file is given but --contacts is model (say --contacts file)");
  const bool custom_object = !a.files.mesh.empty() || !a.files.trajectory.empty();
  check_input(a.files.mesh, "--obj-mesh", {".obj", ".gltf", ".glb"});
  check_input(a.files.trajectory, "--obj-traj", {".npy", ".npz"});
  check_input(a.files.affordance, "--affordance", {".npz"});
  check_input(a.files.contacts, "--contacts-file", {".npz"});
  check_input(a.engine.motion_weights, "--motion-weights", {".npz"}, true);
  check_input(a.engine.contact_weights, "--contact-weights", {".npz"}, true);
  check_input(a.engine.body_model, "--body-model", {".npz"});
  check_input(a.engine.body_disc_weights, "--body-disc-weights", {".npz"}, true);
  check_input(a.engine.interaction_disc_weights, "--interaction-disc-weights", {".npz"}, true);
  check_input(a.engine.halpe_regressor, "--halpe-regressor", {".npy"});
  check_input(a.gen.inject, "--inject", {".npz"});
  if (!a.gen.dump.empty() && lower_extension(a.gen.dump) != ".npz")
    throw InputError("--dump: the file must end in .npz");
  if (a.threads < 0) throw InputError("--threads: expected >= 0 (0 = all cores)");
  check_output_dir(a.output_dir);
  if (a.threads > 0) omp_set_num_threads(a.threads);

  // --- inputs and models -----------------------------------------------------------------------------------
  ObjectInput object;
  if (custom_object) {
    object = load_object(a.files);
  } else {
    object = default_object();
    if (!a.files.affordance.empty() || !a.files.contacts.empty())
      throw InputError(
          "--affordance / --contacts-file need --obj-mesh and --obj-traj (the embedded default has its own)");
  }
  for (const std::string& n : object.notes) reporter.log(n);
  reporter.log("loading models");
  const Engine engine = Engine::load(a.engine);
  for (const std::string& d : engine.description()) reporter.log(d);

  // --- generate and write ----------------------------------------------------------------------------------
  const Generation g = engine.generate(object, a.gen);
  reporter.finish();
  engine.write_outputs(g, object, a.output_dir);
  const double seconds = reporter.elapsed_seconds();
  reporter.log("wrote " + a.output_dir + "/{motion.npz, scene.glb, preview.png} in " + format_duration(seconds));

  if (a.json) {
    nlohmann::json summary = {
        {"status", "ok"},
        {"output_dir", a.output_dir},
        {"files", {"motion.npz", "scene.glb", "preview.png"}},
        {"samples", g.motion.samples},
        {"frames", g.motion.frames},
        {"real_frames", g.real_frames},
        {"seed", a.gen.seed},
        {"steps", g.meta.steps},
        {"seconds", seconds},
        {"trained_weights", g.meta.generation && g.meta.generation->trained_weights},
        {"log", g.log},
    };
    std::printf("%s\n", summary.dump().c_str());
  }
}

}  // namespace

void add_generate_command(CLI::App& app) {
  CLI::App* c = app.add_subcommand(
      "generate", "Generate two people carrying an object along its trajectory (no arguments: the embedded default)");
  auto a = std::make_shared<GenerateArgs>();
  c->add_option("--obj-mesh", a->files.mesh, "object mesh (.obj, .gltf, .glb), metres after --obj-scale");
  c->add_option("--obj-scale", a->files.mesh_scale, "multiplies the mesh's coordinates (0.01 for centimetres)")
      ->capture_default_str();
  c->add_option("--obj-traj", a->files.trajectory, "object trajectory (T, 4, 4) world-from-object, .npy or .npz");
  c->add_option("--affordance", a->files.affordance, ".npz with sampled_scores (N,) (default: a geometric heuristic)");
  c->add_option("--contacts", a->contacts, "where hand contacts come from: model (the contact regressor) or file")
      ->check(CLI::IsMember({"model", "file"}))
      ->capture_default_str();
  c->add_option("--contacts-file", a->files.contacts, "contacts in the gt_contact.npz layout (points, valid)");
  c->add_option("--motion-weights", a->engine.motion_weights,
                "velocity network weights (folder or .npz; default: the embedded models/default/velocity.npz, trained on procedural data)");
  c->add_option("--contact-weights", a->engine.contact_weights,
                "contact regressor weights (folder or .npz; default: the embedded models/default/contact.npz, trained on procedural data)");
  c->add_option("--body-disc-weights", a->engine.body_disc_weights, "body discriminator weights for --prior-guidance");
  c->add_option("--interaction-disc-weights", a->engine.interaction_disc_weights,
                "interaction discriminator weights for --prior-guidance");
  c->add_option("--body-model", a->engine.body_model, "SMPL-X .npz (default: the synthetic stand-in body)");
  c->add_option("--halpe-regressor", a->engine.halpe_regressor,
                "Halpe-26 regressor .npy for --body-model (default: J_regressor_halpe_smplx.npy beside it)");
  c->add_option("--output-dir", a->output_dir, "where motion.npz, scene.glb and preview.png go")->capture_default_str();
  add_physics_options(c, a->physics, true);
  c->add_option("--seed", a->gen.seed, "noise seed")->capture_default_str();
  c->add_option("--steps", a->gen.steps, "Euler steps (default: the weights' manifest, the release's 30)");
  c->add_option("--threads", a->threads, "worker threads (0 = all cores; results do not depend on it)")
      ->capture_default_str();
  c->add_option("--batch", a->gen.samples, "N samples of the same input (sample i = the same seed alone)")
      ->capture_default_str();
  c->add_option("--contact-guidance", a->gen.contact_guidance,
                "contact guidance weight (default: manifest, release 200; 0 = off)");
  c->add_option("--smooth-guidance", a->gen.smooth_guidance,
                "smoothness guidance weight (default: manifest, release 400; 0 = off)");
  c->add_option("--prior-guidance", a->gen.prior_guidance,
                "discriminator guidance weight eta (default: manifest, 0 = off for release weights; > 0 needs "
                "discriminator weights)");
  c->add_flag("--release-hand-order", a->gen.release_hand_order,
              "guidance pulls the right wrist to contact slot 0, as the release does (default: left)");
  c->add_flag("--mask-padded-frames", a->gen.mask_padded_frames,
              "a trajectory shorter than 128 frames: its padded frames get no contacts and no smoothing (default: "
              "conditioned and guided like real frames, as the release)");
  c->add_option("--inject", a->gen.inject,
                ".npz of inputs to use instead of sampling them (x0, surface points, bps, contacts)");
  c->add_option("--dump", a->gen.dump, ".npz to write intermediates to (contacts, cond, every Euler state, out)");
  c->add_flag("--quiet", a->quiet, "print nothing but errors");
  c->add_flag("--json", a->json, "print a machine-readable summary on stdout");
  c->callback([a] {
    try {
      run_generate(*a);
    } catch (const wf::FormatError&) {
      throw;
    } catch (const InputError&) {
      throw;
    } catch (const OutputError&) {
      throw;
    } catch (const std::exception& e) {
      throw InternalError(e.what());
    }
  });
}

}  // namespace stacom::cli
