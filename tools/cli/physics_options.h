// tools/cli/physics_options.h — the stability stage's options as `stacom generate` and `stacom stabilize` take them:
// --physics [PRESET] and the --physics-* knobs over the preset (engine/stability/stage.h, docs/STABILITY.md).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "engine/stacom.h"

namespace stacom::cli {

struct PhysicsArgs {
  PhysicsOptions options;
  std::vector<std::string> weights;  // NAME=VALUE
};

// Adds the options to `cmd`. preset_optional: `--physics` may stand alone (generate: the stage is off unless given);
// otherwise `--physics PRESET` defaults to "auto".
void add_physics_options(CLI::App* cmd, PhysicsArgs& args, bool preset_optional);
// The options with the weights parsed; throws InputError for a malformed NAME=VALUE or an unknown preset or weight.
PhysicsOptions physics_options(const PhysicsArgs& args);

}  // namespace stacom::cli
