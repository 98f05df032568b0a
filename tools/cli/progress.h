// tools/cli/progress.h — what `stacom generate` tells the user while it runs, on stderr: a one-line progress
// bar redrawn in place when stderr is a terminal (stage, step k/K, elapsed, ETA), plain log lines otherwise
// (a line per stage and per tenth of the steps, so that CI logs stay short); nothing but errors with --quiet.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

#include "engine/stacom.h"

namespace stacom::cli {

class ProgressReporter {
 public:
  // terminal: draw the bar (normally isatty(stderr)); quiet: print nothing.
  ProgressReporter(bool terminal, bool quiet, std::FILE* out = stderr);
  // A log line (clears the bar first when one is drawn).
  void log(const std::string& line);
  // A progress event from the engine.
  void update(const Progress& p);
  // Ends the bar's line.
  void finish();
  double elapsed_seconds() const;

 private:
  bool terminal_, quiet_;
  std::FILE* out_;
  std::chrono::steady_clock::time_point start_, stage_start_;
  std::string stage_;
  int last_tenth_ = -1;
  bool bar_drawn_ = false;
  void clear_bar();
};

// "12.3s", "2m05s"
std::string format_duration(double seconds);

}  // namespace stacom::cli
