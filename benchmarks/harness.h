// benchmarks/harness.h — the registration API of `stacom-bench`: named cases, their peers, and the
// timing loop they share.
//
// A case registers itself from its own file in benchmarks/cases/ (the build globs them):
//
//   STACOM_BENCH_CASE(gemm_256x512x512) {
//     bench::Case c;
//     c.name = "gemm_256x512x512";
//     c.description = "y = x·Wᵀ, x (256, 512), W (512, 512)";
//     c.flops = 2.0 * 256 * 512 * 512;             // per repetition
//     c.setup = [](const bench::Context& ctx) {    // allocates and fills inputs, returns the timed work
//       auto state = std::make_shared<...>(...);
//       return bench::Work([state] { ... });
//     };
//     c.peers.push_back(...);                       // optional: the same work done by another library
//     return c;
//   }
//
// The harness calls setup once per (case, thread count), runs the work for warm-up, then times
// repetitions one by one (at least Options::min_reps, more until Options::min_time_s is spent, at
// most Options::max_reps) and reports median / min / max. A peer is timed the same way on the same
// work. A peer with `unset_env` runs in a child process (stacom-bench re-executed in a hidden mode)
// whose environment lacks those variables — this is how OpenBLAS runs with its best kernel while
// the parent environment sets OPENBLAS_CORETYPE. A peer with `self_timed` (a Python script) runs its own copy
// of the same timing loop in a child process and reports the same statistics.
//
// Peak memory: before a case's (or peer's) setup the harness resets the process's resident-set high-water
// mark (Linux: "5" into /proc/self/clear_refs) and reads VmHWM after the timed repetitions.
#pragma once

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace stacom::bench {

// The timed callable: one repetition of the work.
using Work = std::function<void()>;

struct Context {
  int threads = 1;  // OpenMP threads for this run (already set with omp_set_num_threads)
  // A folder that exists for the whole stacom-bench run and is removed at its end: peers that run out of
  // process write their inputs (and may cache e.g. generated weights) below it. Empty in --peer-run children.
  std::string scratch_dir;
};

// How a case and its peers are timed (main.cpp fills it from the command line; a Python peer gets the same
// numbers so that both sides run the same loop).
struct Options {
  int min_reps = 5;         // timed repetitions at least
  int max_reps = 1000;      // and at most
  double min_time_s = 0.5;  // keep repeating until this much time is spent in timed repetitions
  double warmup_s = 0.05;   // untimed repetitions (at least one) for this long
};

struct Stats {
  int reps = 0;
  double median_s = 0, min_s = 0, max_s = 0;
  // The process's resident-set high-water mark over setup + warm-up + timed repetitions (MiB), and the
  // resident set when that mark was reset just before setup (what the process already held: for a Python
  // peer the interpreter and the imported torch). Negative when the platform cannot tell.
  double peak_rss_mb = -1, base_rss_mb = -1;
};

// Thrown by a peer that cannot run on this machine (e.g. `import torch` fails): the harness prints
// "peer <name> skipped: <what>" on stderr and reports the case without it.
struct PeerSkipped : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Peer {
  std::string name;  // e.g. "openblas", "eigen", "torch"
  std::function<Work(const Context&)> setup;
  // Variables removed from the environment of the child process that runs this peer; empty = run
  // in this process.
  std::vector<std::string> unset_env;
  // Optional: which kernel/configuration the peer used, asked after its run (e.g. OpenBLAS's core name).
  std::function<std::string()> kernel;
  // Instead of setup: a peer that times itself out of process (a Python script, benchmarks/python_peer.h)
  // with the given options; returns its statistics and sets *kernel. Throws PeerSkipped when it cannot run.
  std::function<Stats(const Context&, const Options&, std::string* kernel)> self_timed;
};

struct Case {
  std::string name;         // unique; `--case` matches it exactly or by prefix
  std::string description;  // one line for --list
  double flops = 0;         // floating-point operations per repetition (0: no GFLOP/s reported)
  std::function<Work(const Context&)> setup;
  std::vector<Peer> peers;
  // Optional: which of our kernels ran (e.g. "gemm_f32_avx512_14x32").
  std::function<std::string()> kernel;
  // When true, `flops` is one thread's share and every thread does that much (the `peak` loops):
  // the harness multiplies it by the thread count.
  bool flops_per_thread = false;
  // Optional cap on the timed repetitions of this case and its peers (0: Options::max_reps); for cases that
  // take seconds per repetition, so that a full run of stacom-bench stays in minutes.
  int max_reps = 0;
};

// Called by STACOM_BENCH_CASE / STACOM_BENCH_CASES before main(); the factories run when main()
// asks for the cases. Returns a dummy value for the static initialiser.
int register_case(std::function<Case()> make);
int register_cases(std::function<std::vector<Case>()> make);

// The cases registered so far, in name order.
std::vector<Case> registered_cases();

// Keeps the compiler from optimising away a result.
void do_not_optimise(const void* p);

}  // namespace stacom::bench

#define STACOM_BENCH_CONCAT_INNER(a, b) a##b
#define STACOM_BENCH_CONCAT(a, b) STACOM_BENCH_CONCAT_INNER(a, b)
// Defines a function returning a Case and registers it at static-initialisation time.
#define STACOM_BENCH_CASE(ident)                                                           \
  static ::stacom::bench::Case STACOM_BENCH_CONCAT(stacom_bench_make_, ident)();           \
  [[maybe_unused]] static const int STACOM_BENCH_CONCAT(stacom_bench_registered_, ident) = \
      ::stacom::bench::register_case(&STACOM_BENCH_CONCAT(stacom_bench_make_, ident));     \
  static ::stacom::bench::Case STACOM_BENCH_CONCAT(stacom_bench_make_, ident)()
// The same for a function returning several cases (e.g. one per shape).
#define STACOM_BENCH_CASES(ident)                                                             \
  static std::vector<::stacom::bench::Case> STACOM_BENCH_CONCAT(stacom_bench_make_, ident)(); \
  [[maybe_unused]] static const int STACOM_BENCH_CONCAT(stacom_bench_registered_, ident) =    \
      ::stacom::bench::register_cases(&STACOM_BENCH_CONCAT(stacom_bench_make_, ident));       \
  static std::vector<::stacom::bench::Case> STACOM_BENCH_CONCAT(stacom_bench_make_, ident)()
