// tools/cli/commands.h — each `stacom` subcommand registers itself on the CLI11 app here.
// A command's callback returns through the exit codes of tools/cli/exit_codes.h.
#pragma once

#include <CLI/CLI.hpp>

namespace stacom::cli {

void add_info_command(CLI::App& app);
void add_inspect_command(CLI::App& app);            // inspect (inspect.cpp)
void add_make_test_weights_command(CLI::App& app);  // make-test-weights (make_test_weights.cpp)
void add_generate_command(CLI::App& app);           // generate (generate.cpp)
void add_eval_command(CLI::App& app);               // eval (eval.cpp)
void add_synth_command(CLI::App& app);              // synth (synth.cpp)
void add_stabilize_command(CLI::App& app);          // stabilize (stabilize.cpp)
void add_training_data_command(CLI::App& app);      // training-data (training_data.cpp)

}  // namespace stacom::cli
