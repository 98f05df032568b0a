// tools/cli/main.cpp — the `stacom` command-line tool: parses the command line with CLI11 and
// turns every error into a one-line message and a documented exit code (exit_codes.h): the error kinds of
// engine/errors.h map to 4 (OutputError) and 5 (InternalError); every other error is a bad input (3).
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "engine/errors.h"
#include "tools/cli/commands.h"
#include "tools/cli/exit_codes.h"

int main(int argc, char** argv) {
  using namespace stacom::cli;
  CLI::App app{"stacom — two humans carrying an object together: motion generation on the CPU"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "stacom " STACOM_VERSION);
  add_info_command(app);
  add_inspect_command(app);
  add_make_test_weights_command(app);
  add_generate_command(app);
  add_eval_command(app);
  add_synth_command(app);
  add_stabilize_command(app);
  add_training_data_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  } catch (const stacom::OutputError& e) {
    std::fprintf(stderr, "stacom: error: %s\n", e.what());
    return kExitOutputError;
  } catch (const stacom::InternalError& e) {
    std::fprintf(stderr, "stacom: internal error (a bug, please report): %s\n", e.what());
    return kExitInternal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stacom: error: %s\n", e.what());
    return kExitBadInput;
  }
  return kExitOk;
}
