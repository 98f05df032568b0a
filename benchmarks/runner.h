// benchmarks/runner.h — the harness internals main.cpp drives: timing statistics, running a peer
// in a child process, the machine's measured FMA peak. Cases need only harness.h.
#pragma once

#include <string>
#include <vector>

#include "benchmarks/harness.h"

namespace stacom::bench {

// Warm-up, then adaptive repetitions (Options); each repetition timed alone with a steady clock.
Stats time_work(const Work& work, const Options& options);

// The options a case runs with: `options` with the case's repetition cap (Case::max_reps) applied.
Options options_for(const Case& c, Options options);

// Peak memory (Linux /proc; elsewhere both return −1). reset_peak_rss() first returns freed heap to the
// system (malloc_trim, so that what an earlier case freed does not count), then resets VmHWM to the current
// resident set and returns that (MiB). peak_rss_mb() is VmHWM since the last reset (MiB).
double reset_peak_rss();
double peak_rss_mb();

// A child process: argv[0] is the program's path; its environment is ours minus `unset_env` plus `set_env`
// ("KEY=value" entries, replacing ours). stdout is captured, stderr goes to ours.
struct ChildResult {
  int exit_code = -1;  // −1: killed by a signal
  std::string out;
};
ChildResult run_child(const std::vector<std::string>& argv, const std::vector<std::string>& unset_env,
                      const std::vector<std::string>& set_env = {});

// Parses a peer's report: the last non-empty line of `output`, one JSON object {reps, median_s, min_s, max_s,
// kernel, peak_rss_mb, base_rss_mb} (the last three optional). An object with a "skipped" entry throws
// PeerSkipped with its text; anything else unexpected throws std::runtime_error naming `who`.
Stats parse_peer_report(const std::string& output, const std::string& who, std::string* kernel);

// Runs `peer` of `case_name` in a child: this executable re-run with --peer-run, its environment
// without peer.unset_env. Returns the child's statistics and reported kernel; throws
// std::runtime_error with the child's message on failure.
Stats run_peer_in_child(const std::string& case_name, const Peer& peer, int threads, const Options& options,
                        std::string* kernel);

// The hidden --peer-run mode: times peer `peer_name` of case `case_name` here and prints one JSON
// object {reps, median_s, min_s, max_s, kernel, peak_rss_mb, base_rss_mb} on stdout. Returns the process exit code.
int peer_run_main(const std::string& case_name, const std::string& peer_name, int threads, const Options& options);

// Measured fp32 FMA throughput of this machine with `threads` threads (GFLOP/s), from a
// register-only FMA loop with the widest vectors the CPU supports (benchmarks/peak_fma_*.cpp).
struct PeakResult {
  double gflops = 0;
  std::string isa;  // "avx512", "avx2" or "generic"
};
PeakResult measure_fma_peak(int threads, const std::string& isa_name = "");

}  // namespace stacom::bench
