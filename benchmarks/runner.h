// benchmarks/runner.h — the harness internals main.cpp drives: timing statistics, running a peer
// in a child process, the machine's measured FMA peak. Cases need only harness.h.
#pragma once

#include <string>
#include <vector>

#include "benchmarks/harness.h"

namespace stacom::bench {

struct Options {
  int min_reps = 5;          // timed repetitions at least
  int max_reps = 1000;       // and at most
  double min_time_s = 0.5;   // keep repeating until this much time is spent in timed repetitions
  double warmup_s = 0.05;    // untimed repetitions (at least one) for this long
};

struct Stats {
  int reps = 0;
  double median_s = 0, min_s = 0, max_s = 0;
};

// Warm-up, then adaptive repetitions (Options); each repetition timed alone with a steady clock.
Stats time_work(const Work& work, const Options& options);

// Runs `peer` of `case_name` in a child: this executable re-run with --peer-run, its environment
// without peer.unset_env. Returns the child's statistics and reported kernel; throws
// std::runtime_error with the child's message on failure.
Stats run_peer_in_child(const std::string& case_name, const Peer& peer, int threads, const Options& options,
                        std::string* kernel);

// The hidden --peer-run mode: times peer `peer_name` of case `case_name` here and prints one JSON
// object {reps, median_s, min_s, max_s, kernel} on stdout. Returns the process exit code.
int peer_run_main(const std::string& case_name, const std::string& peer_name, int threads, const Options& options);

// Measured fp32 FMA throughput of this machine with `threads` threads (GFLOP/s), from a
// register-only FMA loop with the widest vectors the CPU supports (benchmarks/peak_fma_*.cpp).
struct PeakResult {
  double gflops = 0;
  std::string isa;  // "avx512", "avx2" or "generic"
};
PeakResult measure_fma_peak(int threads, const std::string& isa_name = "");

}  // namespace stacom::bench
