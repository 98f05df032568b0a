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
#include "tools/cli/jobs.h"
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
  std::string jobs, shard = "0/1";  // --jobs FILE.jsonl, --shard i/n
  bool overwrite = false;
  int threads = 0;
  bool quiet = false, json = false;
};

// The checks of the weights and body files both modes share.
void check_engine_inputs(const GenerateArgs& a) {
  check_input(a.engine.motion_weights, "--motion-weights", {".npz"}, true);
  check_input(a.engine.contact_weights, "--contact-weights", {".npz"}, true);
  check_input(a.engine.body_model, "--body-model", {".npz"});
  check_input(a.engine.body_disc_weights, "--body-disc-weights", {".npz"}, true);
  check_input(a.engine.interaction_disc_weights, "--interaction-disc-weights", {".npz"}, true);
  check_input(a.engine.halpe_regressor, "--halpe-regressor", {".npy"});
  if (a.threads < 0) throw InputError("--threads: expected >= 0 (0 = all cores)");
  if (a.threads > 0) omp_set_num_threads(a.threads);
}

// The first line of an error message (a job's report is one line).
std::string first_line(const std::string& message) { return message.substr(0, message.find('\n')); }

// --jobs: every job of the file (of this shard) with the models loaded once; a failed job is reported and the
// others go on; a job whose three outputs exist is skipped unless --overwrite. Throws InputError at the end when
// any job failed (exit 3), after the summary.
void run_jobs(GenerateArgs& a) {
  const bool terminal = ::isatty(::fileno(stderr)) == 1;
  ProgressReporter reporter(terminal, a.quiet);
  a.gen.physics = physics_options(a.physics);
  const Shard shard = parse_shard(a.shard);
  check_engine_inputs(a);
  const std::vector<JobLine> all = read_jobs(a.jobs);
  std::vector<const JobLine*> mine;
  for (const JobLine& j : all)
    if (shard.takes(j.index)) mine.push_back(&j);
  reporter.log(a.jobs + ": " + std::to_string(all.size()) + " jobs, " + std::to_string(mine.size()) +
               " in shard " + a.shard);
  reporter.log("loading models");
  const Engine engine = Engine::load(a.engine);
  for (const std::string& d : engine.description()) reporter.log(d);

  int done = 0, skipped = 0;
  double generating = 0;  // seconds spent in the jobs done
  nlohmann::json failed = nlohmann::json::array();
  const auto fail = [&](const JobLine& j, const std::string& error) {
    failed.push_back({{"line", j.line}, {"error", first_line(error)}});
    reporter.log("line " + std::to_string(j.line) + ": FAILED: " + first_line(error));
  };
  for (size_t k = 0; k < mine.size(); ++k) {
    const JobLine& j = *mine[k];
    const std::string head = "[" + std::to_string(k + 1) + "/" + std::to_string(mine.size()) + "] line " +
                             std::to_string(j.line);
    if (!j.job) {
      fail(j, j.error);
      continue;
    }
    const Job& job = *j.job;
    if (!a.overwrite && outputs_exist(job.out)) {
      ++skipped;
      reporter.log(head + ": " + job.out + " has its outputs, skipped (--overwrite to redo)");
      continue;
    }
    const double t0 = reporter.elapsed_seconds();
    try {
      const ObjectInput object = job.files.mesh.empty() ? default_object() : load_object(job.files);
      GenerateOptions options = a.gen;
      if (job.seed) options.seed = *job.seed;
      if (job.samples) options.samples = *job.samples;
      options.log = [&](const std::string& line) {
        if (line.rfind("warning", 0) == 0) reporter.log(head + ": " + line);
      };
      const Generation g = engine.generate(object, options);
      engine.write_outputs(g, object, job.out);
      ++done;
      generating += reporter.elapsed_seconds() - t0;
      const double eta = generating / double(done) * double(mine.size() - k - 1);  // the jobs left at this pace
      char line[128];
      std::snprintf(line, sizeof line, ": %lld frames, seed %llu, %.1fs", static_cast<long long>(g.motion.frames),
                    static_cast<unsigned long long>(options.seed), reporter.elapsed_seconds() - t0);
      reporter.log(head + ": " + job.out + line + (k + 1 < mine.size() ? ", ETA " + format_duration(eta) : ""));
    } catch (const std::exception& e) {
      fail(j, e.what());
    }
  }
  const double seconds = reporter.elapsed_seconds();
  reporter.log("jobs: " + std::to_string(done) + " done, " + std::to_string(skipped) + " skipped (outputs exist), " +
               std::to_string(failed.size()) + " failed, in " + format_duration(seconds));
  if (a.json)
    std::printf("%s\n", nlohmann::json({{"status", failed.empty() ? "ok" : "failed"},
                                        {"jobs", all.size()},
                                        {"shard", a.shard},
                                        {"in_shard", mine.size()},
                                        {"done", done},
                                        {"skipped", skipped},
                                        {"failed", failed},
                                        {"seconds", seconds}})
                             .dump()
                             .c_str());
  if (!failed.empty())
    throw InputError(std::to_string(failed.size()) + " of " + std::to_string(mine.size()) +
                     " jobs failed (first: line " + std::to_string(failed[0]["line"].get<int>()) + ")");
}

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
  check_input(a.gen.inject, "--inject", {".npz"});
  if (!a.gen.dump.empty() && lower_extension(a.gen.dump) != ".npz")
    throw InputError("--dump: the file must end in .npz");
  check_output_dir(a.output_dir);
  check_engine_inputs(a);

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
  c->add_option("--window-overlap", a->gen.window_overlap,
                "a trajectory longer than 128 frames: frames each 128-frame window shares with the previous one "
                "(the first quarter held to it while sampling, the rest cross-faded)")
      ->check(CLI::Range(2, 112))
      ->capture_default_str();
  c->add_flag("--first-window", a->gen.first_window_only,
              "only the first 128 frames of a longer trajectory, as the release does (default: the whole trajectory)");
  c->add_option("--inject", a->gen.inject,
                ".npz of inputs to use instead of sampling them (x0, surface points, bps, contacts)");
  c->add_option("--dump", a->gen.dump, ".npz to write intermediates to (contacts, cond, every Euler state, out)");
  c->add_option("--jobs", a->jobs,
                "a .jsonl job file, one generation per line (mesh, trajectory, affordance, contacts, seed, out; "
                "README: Many generations); the models are loaded once, a failed job does not stop the others");
  c->add_option("--shard", a->shard, "with --jobs: i/n takes every n-th job from the i-th (array jobs)")
      ->capture_default_str();
  c->add_flag("--overwrite", a->overwrite, "with --jobs: redo jobs whose outputs exist (default: skip them)");
  c->add_flag("--quiet", a->quiet, "print nothing but errors");
  c->add_flag("--json", a->json, "print a machine-readable summary on stdout");
  c->callback([a, c] {
    try {
      if (a->jobs.empty()) {
        for (const char* flag : {"--shard", "--overwrite"})
          if (c->count(flag)) throw InputError(std::string(flag) + " needs --jobs FILE.jsonl");
        run_generate(*a);
        return;
      }
      for (const char* flag : {"--obj-mesh", "--obj-scale", "--obj-traj", "--affordance", "--contacts", "--contacts-file",
                               "--output-dir", "--inject", "--dump"})
        if (c->count(flag))
          throw InputError(std::string(flag) + ": not with --jobs (each job line names its own inputs and \"out\")");
      run_jobs(*a);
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
