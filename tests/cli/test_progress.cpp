// tests/cli/test_progress.cpp — the progress reporter of `stacom generate` (tools/cli/progress.h): a bar redrawn in
// place on a terminal (stage, step k/K, elapsed, ETA), a short list of plain lines otherwise, nothing with --quiet.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "tools/cli/progress.h"

using namespace stacom;

namespace {

// Everything the reporter writes for a 100-step sampling stage after a geometry stage and one log line.
std::string report(bool terminal, bool quiet) {
  std::FILE* f = std::tmpfile();
  REQUIRE(f != nullptr);
  {
    cli::ProgressReporter r(terminal, quiet, f);
    r.update({"geometry", 0, 0});
    r.log("a log line");
    for (int k = 0; k <= 100; ++k) r.update({"sampling", k, 100});
    r.finish();
  }
  std::rewind(f);
  std::string text;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) text.append(buf, n);
  std::fclose(f);
  return text;
}

}  // namespace

TEST_CASE("progress: a bar with stage, step k/K, elapsed and ETA on a terminal") {
  const std::string t = report(true, false);
  CHECK(t.find("\r") != std::string::npos);
  CHECK(t.find("sampling") != std::string::npos);
  CHECK(t.find("50/100") != std::string::npos);
  CHECK(t.find("[############............]") != std::string::npos);  // half of the 24 cells at step 50
  CHECK(t.find("elapsed") != std::string::npos);
  CHECK(t.find("ETA") != std::string::npos);
  CHECK(t.find("stacom: a log line\n") != std::string::npos);
}

TEST_CASE("progress: plain lines otherwise, one per stage and per tenth of the steps; nothing when quiet") {
  const std::string t = report(false, false);
  CHECK(t.find("\r") == std::string::npos);
  const long lines = std::count(t.begin(), t.end(), '\n');
  CHECK(lines == 1 + 1 + 11);  // geometry, the log line, sampling at 0, 10, ..., 100 %
  CHECK(t.find("stacom: sampling step 100/100") != std::string::npos);
  CHECK(report(true, true).empty());
  CHECK(report(false, true).empty());
}

TEST_CASE("progress: durations") {
  CHECK(cli::format_duration(3.25) == "3.2s");
  CHECK(cli::format_duration(125) == "2m05s");
  CHECK(cli::format_duration(-1) == "?");
}
