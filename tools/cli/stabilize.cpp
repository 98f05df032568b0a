// tools/cli/stabilize.cpp — `stacom stabilize`: the stability stage (engine/stability/motion_stage.h) on a
// motion.npz that exists already (a generated one, the procedural baseline's, a data set's), written to a new
// motion.npz whose meta records what the stage did. `stacom eval --physics` on both files gives the before and
// after of docs/STABILITY.md.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/body/body_model.h"
#include "engine/body/synthetic_body.h"
#include "engine/errors.h"
#include "engine/geometry/mesh.h"
#include "engine/output/motion_npz.h"
#include "engine/stability/motion_stage.h"
#include "tools/cli/commands.h"
#include "tools/cli/input_checks.h"
#include "tools/cli/physics_options.h"
#include "tools/cli/progress.h"

namespace stacom::cli {

namespace {

namespace fs = std::filesystem;

struct StabilizeArgs {
  std::string motion, object, output, body_model;
  double obj_scale = 1.0;
  uint64_t seed = 1;
  PhysicsArgs physics;
  bool json = false, quiet = false;
};

void run_stabilize(StabilizeArgs& a) {
  check_input(a.motion, "--motion", {".npz"});
  check_input(a.object, "--object", {".obj", ".gltf", ".glb"});
  check_input(a.body_model, "--body-model", {".npz"});
  if (lower_extension(a.output) != ".npz") throw InputError("--output: expected a .npz file name, got " + a.output);
  const fs::path parent = fs::absolute(fs::path(a.output)).parent_path();
  check_output_dir(parent.string());
  const PhysicsOptions physics = physics_options(a.physics);
  stability::StageOptions options = stability::stage_options_from(physics);

  const bool terminal = ::isatty(::fileno(stderr)) == 1;
  ProgressReporter reporter(terminal, a.quiet);
  output::MotionFile motion = output::read_motion_npz(a.motion);
  geometry::LoadOptions lo;
  lo.scale = a.obj_scale;
  const geometry::LoadedMesh object = geometry::load_mesh(a.object, lo);
  for (const std::string& w : object.warnings) reporter.log("object: " + w);
  std::unique_ptr<body::BodyModel> loaded;
  if (!a.body_model.empty()) loaded = std::make_unique<body::BodyModel>(body::load_body_model(a.body_model));
  const body::BodyModel& model = loaded ? *loaded : body::default_body_model();
  reporter.log("body model: " +
               (a.body_model.empty() ? std::string("the synthetic stand-in (not SMPL-X)") : a.body_model));
  reporter.log(std::string("physics: preset ") + stability::preset_name(options.preset) + ", " +
               std::to_string(options.search.generations) + " generations of " +
               std::to_string(options.search.population) + " rollouts per frame, every " +
               std::to_string(options.frame_stride) + ". contact frame");

  options.progress = [&reporter](int done, int total, const std::string& rate) {
    reporter.update(Progress{"physics", done, total, rate});
  };
  stability::StageReport report;
  try {
    report = stability::stabilize_motion(model, motion, object.mesh, physics.object_mass, 0, a.seed, options);
  } catch (const std::invalid_argument& e) {
    throw InputError(a.motion + ": " + e.what());
  }
  reporter.finish();

  nlohmann::json meta = nlohmann::json::parse(motion.meta_json, nullptr, false);
  if (!meta.is_object()) meta = nlohmann::json::object();
  nlohmann::json record = {{"preset", stability::preset_name(options.preset)},
                           {"seed", a.seed},
                           {"summary", report.summary()},
                           {"refined_frames", report.refined},
                           {"kept_frames", report.kept},
                           {"rollouts", report.rollouts},
                           {"warnings", report.warnings}};
  meta["stabilized"] = record;
  motion.meta_json = meta.dump();
  output::write_motion_npz(a.output, motion);

  if (a.json) {
    nlohmann::json j = record;
    j["output"] = a.output;
    j["world_steps"] = report.world_steps;
    j["seconds"] = report.seconds;
    nlohmann::json frames = nlohmann::json::array();
    for (const stability::StageFrame& f : report.frames)
      frames.push_back(
          {{"sample", f.sample},
           {"frame", f.frame},
           {"refined", f.refined},
           {"unrefined_cost", std::isfinite(f.unrefined_cost) ? nlohmann::json(f.unrefined_cost) : nullptr},
           {"best_cost", std::isfinite(f.best_cost) ? nlohmann::json(f.best_cost) : nullptr}});
    j["frames"] = frames;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    for (const std::string& w : report.warnings) reporter.log("warning: " + w);
    std::printf("%s\nwrote %s\n", report.summary().c_str(), a.output.c_str());
  }
}

}  // namespace

void add_stabilize_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "stabilize",
      "Run the stability stage (ODE humanoids under PD searched by CMA-ES) on an existing motion.npz and write the "
      "refined motion (docs/STABILITY.md)");
  auto a = std::make_shared<StabilizeArgs>();
  cmd->add_option("--motion", a->motion, "the motion.npz to refine (its object poses are the trajectory)")->required();
  cmd->add_option("--object", a->object, "the object mesh (OBJ/GLB/glTF), in its own frame")->required();
  cmd->add_option("--output", a->output, "the refined motion.npz to write")->required();
  cmd->add_option("--obj-scale", a->obj_scale, "multiplies the mesh's coordinates (0.01 for centimetre OBJs)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--body-model", a->body_model, "SMPL-X .npz (default: the synthetic stand-in body)");
  cmd->add_option("--seed", a->seed, "the search's seed (the same seed gives the same bits)")->capture_default_str();
  add_physics_options(cmd, a->physics, false);
  cmd->add_flag("--json", a->json, "print one JSON object (per frame costs) instead of the summary");
  cmd->add_flag("--quiet", a->quiet, "print nothing but errors and the result");
  cmd->callback([a] { run_stabilize(*a); });
}

}  // namespace stacom::cli
