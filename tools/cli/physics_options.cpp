// tools/cli/physics_options.cpp — see physics_options.h.
#include "tools/cli/physics_options.h"

#include <stdexcept>

#include "engine/errors.h"
#include "engine/stability/stage.h"

namespace stacom::cli {

void add_physics_options(CLI::App* cmd, PhysicsArgs& a, bool preset_optional) {
  const std::string presets = "release (the release's search and cost) or paper (L_sim + L_sta); auto: " +
                              std::string(stability::preset_name(stability::kDefaultPreset));
  CLI::Option* preset =
      cmd->add_option("--physics", a.options.preset,
                      preset_optional ? "the stability stage at step K-2, alone or with a preset: " + presets
                                      : "the stability stage's preset: " + presets);
  preset->check(CLI::IsMember({"auto", "release", "paper"}));
  if (preset_optional)
    preset->expected(0, 1)->default_str("auto");
  else
    a.options.preset = "auto";
  cmd->add_option("--physics-generations", a.options.generations, "CMA-ES generations per frame (default: preset, 20)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--physics-population", a.options.population, "rollouts per generation (default: preset, 12)")
      ->check(CLI::Range(2, 1000000));
  cmd->add_option("--physics-sigma", a.options.sigma, "CMA-ES initial step size (default: preset, 0.3)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--physics-stride", a.options.frame_stride,
                  "refine every n-th frame with a contact (default: preset, 3)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--physics-smoothing", a.options.smoothing_sigma,
                  "temporal smoothing sigma in frames after the stage (default: release 2, paper 0)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--physics-write-back", a.options.write_back,
                  "what a refined frame takes: simulated (the best rollout's simulated state, as the release and "
                  "the paper) or targets (the PD targets that drove it)")
      ->check(CLI::IsMember({"simulated", "targets"}))
      ->capture_default_str();
  cmd->add_option("--physics-root", a.options.root,
                  "the humanoids' roots: kinematic (at their targets, as the release) or residual (free, held by a "
                  "residual root force)")
      ->check(CLI::IsMember({"kinematic", "residual"}))
      ->capture_default_str();
  cmd->add_option("--physics-collision", a.options.collision,
                  "the object's collision shape: hull (its convex hull, as the release) or trimesh (the mesh itself)")
      ->check(CLI::IsMember({"hull", "trimesh"}))
      ->capture_default_str();
  cmd->add_flag("--physics-spread", a.options.spread,
                "the frames between refined ones take their corrections interpolated (default: only the searched "
                "frames change, as the release)");
  cmd->add_option("--physics-threads", a.options.threads, "threads of the stage (0 = all; results do not depend on it)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--physics-weight", a.weights,
                  "a cost weight NAME=VALUE (repeatable): wrist, wrist_shell, penetration, drift (release); body, "
                  "object_rotation, object_position, force, torque, energy, energy_scale (paper)");
  cmd->add_option("--object-mass", a.options.object_mass, "the carried object's mass in the simulation, kg")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

PhysicsOptions physics_options(const PhysicsArgs& a) {
  PhysicsOptions o = a.options;
  for (const std::string& w : a.weights) {
    const size_t eq = w.find('=');
    double value = 0;
    size_t used = 0;
    try {
      if (eq == std::string::npos || eq == 0) throw std::invalid_argument("no NAME=");
      value = std::stod(w.substr(eq + 1), &used);
    } catch (const std::exception&) {
      throw InputError("--physics-weight " + w + ": expected NAME=VALUE, e.g. drift=20");
    }
    if (used != w.size() - eq - 1) throw InputError("--physics-weight " + w + ": expected NAME=VALUE, e.g. drift=20");
    o.weights.emplace_back(w.substr(0, eq), value);
  }
  try {
    if (!o.preset.empty()) (void)stability::stage_options_from(o);  // every name and value checked now
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("--physics: ") + e.what());
  }
  return o;
}

}  // namespace stacom::cli
