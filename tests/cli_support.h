// tests/cli_support.h — running the built `stacom` binary from a test as a user would: the exit code and
// what it printed. Tests that need the binary skip (with a message) when it has not been built.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/test_support.h"

namespace stacom::test {

struct CliRun {
  int exit_code = -1;
  std::string out, err;
};

// Runs `stacom ARGS` with stdout and stderr captured in files under `dir`.
inline CliRun run_stacom(const std::string& args, const std::string& dir) {
  const std::string bin = binary_dir() + "/tools/stacom";
  const std::string out = dir + "/stdout.txt", err = dir + "/stderr.txt";
  const int status = std::system((bin + " " + args + " >" + out + " 2>" + err).c_str());
  CliRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::stringstream o, e;
  o << std::ifstream(out).rdbuf();
  e << std::ifstream(err).rdbuf();
  r.out = o.str();
  r.err = e.str();
  return r;
}

inline bool have_stacom_binary() {
  if (std::filesystem::exists(binary_dir() + "/tools/stacom")) return true;
  std::fprintf(stderr, "SKIP: %s/tools/stacom not built\n", binary_dir().c_str());
  return false;
}

}  // namespace stacom::test
