// tools/cli/exit_codes.h — documented exit codes of `stacom` (also in README.md).
#pragma once

namespace stacom::cli {

enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 2,        // bad command line (CLI11 parse errors also exit 2... see main.cpp)
  kExitBadInput = 3,     // an input file is missing, malformed or inconsistent
  kExitOutputError = 4,  // an output could not be written
  kExitInternal = 5,     // a bug: please report
};

}  // namespace stacom::cli
