// tools/cli/info.cpp — `stacom info`: version, CPU features and the linked libraries' configuration.
#include <cstdio>

#include "engine/version.h"
#include "physics/ode_runtime.h"
#include "tools/cli/commands.h"
#include "tools/cli/exit_codes.h"

namespace stacom::cli {

void add_info_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("info", "Print the version, CPU features and library configuration");
  cmd->callback([] {
    std::printf("stacom %s\n", stacom::version());
    physics::ensure_ode_initialised();
    std::string why;
    const bool ok = physics::ode_configuration_supported(&why);
    std::printf("ode: %s%s%s\n", physics::ode_configuration().c_str(), ok ? "" : "  WARNING: ", why.c_str());
  });
}

}  // namespace stacom::cli
