// tools/cli/info.cpp — `stacom info`: version, CPU features, the linked libraries' configuration and the embedded
// default models with what they were trained on.
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/models/default_models.h"
#include "engine/version.h"
#include "physics/ode_runtime.h"
#include "tools/cli/commands.h"
#include "tools/cli/exit_codes.h"

namespace stacom::cli {

namespace {

// "trained on procedural data (stacom synth seed 16, 3000 candidates), 4000 steps" from a manifest's provenance.
std::string provenance_line(const nlohmann::json& p) {
  if (!p.is_object()) return "no provenance";
  if (p.contains("trained") && p["trained"].is_boolean() && !p["trained"].get<bool>())
    return "NOT trained (" + p.value("source", std::string("random weights")) + ")";
  std::string line = p.value("source", std::string("trained"));
  if (p.contains("data") && p["data"].is_object() && p["data"].contains("seed"))
    line += "; data seed " + p["data"]["seed"].dump() + ", " + p["data"].value("candidates", nlohmann::json()).dump() +
            " candidates";
  if (p.contains("steps")) line += "; " + p["steps"].dump() + " steps";
  return line;
}

}  // namespace

void add_info_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "info", "Print the version, CPU features, library configuration and the embedded default models");
  cmd->callback([] {
    std::printf("stacom %s\n", stacom::version());
    physics::ensure_ode_initialised();
    std::string why;
    const bool ok = physics::ode_configuration_supported(&why);
    std::printf("ode: %s%s%s\n", physics::ode_configuration().c_str(), ok ? "" : "  WARNING: ", why.c_str());
    std::printf("default models (docs/TRAINING.md):\n");
    for (const models::DefaultModel which : models::kAllDefaultModels) {
      const wf::WeightsFile file = models::open_default_model(which);
      std::printf("  %-30s %s: %s\n", models::default_model_file(which), file.manifest().architecture.c_str(),
                  provenance_line(file.manifest().provenance).c_str());
    }
  });
}

}  // namespace stacom::cli
