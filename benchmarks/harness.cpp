// benchmarks/harness.cpp — case registry, the timing loop, and peers run in child processes.
#include "benchmarks/harness.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <omp.h>

#include "benchmarks/runner.h"

extern char** environ;

namespace stacom::bench {

namespace {

// The factories registered by STACOM_BENCH_CASE(S). Filled during static initialisation only and
// read by main(); a function-local static so that registration order between files is safe.
std::vector<std::function<std::vector<Case>()>>& factories() {
  static std::vector<std::function<std::vector<Case>()>> list;
  return list;
}

}  // namespace

int register_case(std::function<Case()> make) {
  factories().push_back([make] { return std::vector<Case>{make()}; });
  return 0;
}

int register_cases(std::function<std::vector<Case>()> make) {
  factories().push_back(std::move(make));
  return 0;
}

std::vector<Case> registered_cases() {
  std::vector<Case> all;
  for (const auto& make : factories())
    for (Case& c : make()) all.push_back(std::move(c));
  std::sort(all.begin(), all.end(), [](const Case& a, const Case& b) { return a.name < b.name; });
  return all;
}

void do_not_optimise(const void* p) {
  // An opaque use of p: the compiler must assume the pointed-to memory is read.
  __asm__ volatile("" : : "r"(p) : "memory");
}

Stats time_work(const Work& work, const Options& options) {
  using clock = std::chrono::steady_clock;
  const auto seconds_since = [](clock::time_point t0) {
    return std::chrono::duration<double>(clock::now() - t0).count();
  };
  // Warm-up: caches, page faults of first-touch buffers, OpenMP thread start-up.
  const auto warm0 = clock::now();
  do work();
  while (seconds_since(warm0) < options.warmup_s);

  std::vector<double> times;
  double spent = 0;
  while (int(times.size()) < options.min_reps || (spent < options.min_time_s && int(times.size()) < options.max_reps)) {
    const auto t0 = clock::now();
    work();
    const double t = seconds_since(t0);
    times.push_back(t);
    spent += t;
  }
  std::sort(times.begin(), times.end());
  Stats s;
  s.reps = int(times.size());
  const size_t n = times.size();
  s.median_s = n % 2 ? times[n / 2] : 0.5 * (times[n / 2 - 1] + times[n / 2]);
  s.min_s = times.front();
  s.max_s = times.back();
  return s;
}

Stats run_peer_in_child(const std::string& case_name, const Peer& peer, int threads, const Options& options,
                        std::string* kernel) {
  // argv of the child: this executable in the hidden --peer-run mode.
  std::vector<std::string> args = {"/proc/self/exe",
                                   "--peer-run",
                                   case_name,
                                   "--peer",
                                   peer.name,
                                   "--threads",
                                   std::to_string(threads),
                                   "--reps",
                                   std::to_string(options.min_reps),
                                   "--min-time",
                                   std::to_string(options.min_time_s)};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  // The environment minus the peer's unset_env.
  std::vector<char*> envp;
  for (char** e = environ; *e; ++e) {
    const std::string entry = *e;
    const std::string key = entry.substr(0, entry.find('='));
    if (std::find(peer.unset_env.begin(), peer.unset_env.end(), key) == peer.unset_env.end()) envp.push_back(*e);
  }
  envp.push_back(nullptr);

  int out_pipe[2];
  if (pipe(out_pipe) != 0) throw std::runtime_error("peer " + peer.name + ": pipe() failed");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, out_pipe[0]);
  posix_spawn_file_actions_addclose(&actions, out_pipe[1]);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  close(out_pipe[1]);
  if (rc != 0) {
    close(out_pipe[0]);
    throw std::runtime_error("peer " + peer.name + ": cannot start child process: " + std::strerror(rc));
  }
  std::string output;
  char buffer[4096];
  for (ssize_t got; (got = read(out_pipe[0], buffer, sizeof buffer)) > 0;) output.append(buffer, size_t(got));
  close(out_pipe[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("peer " + peer.name + " of " + case_name + ": child process failed");

  const nlohmann::json j = nlohmann::json::parse(output, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("median_s"))
    throw std::runtime_error("peer " + peer.name + ": unexpected child output: " + output);
  Stats s;
  s.reps = j.value("reps", 0);
  s.median_s = j.value("median_s", 0.0);
  s.min_s = j.value("min_s", 0.0);
  s.max_s = j.value("max_s", 0.0);
  if (kernel) *kernel = j.value("kernel", std::string());
  return s;
}

int peer_run_main(const std::string& case_name, const std::string& peer_name, int threads, const Options& options) {
  for (const Case& c : registered_cases()) {
    if (c.name != case_name) continue;
    for (const Peer& p : c.peers) {
      if (p.name != peer_name) continue;
      omp_set_num_threads(threads);
      Context ctx;
      ctx.threads = threads;
      const Work work = p.setup(ctx);
      const Stats s = time_work(work, options);
      nlohmann::json j;
      j["reps"] = s.reps;
      j["median_s"] = s.median_s;
      j["min_s"] = s.min_s;
      j["max_s"] = s.max_s;
      j["kernel"] = p.kernel ? p.kernel() : std::string();
      std::printf("%s\n", j.dump().c_str());
      return 0;
    }
  }
  std::fprintf(stderr, "stacom-bench: --peer-run: no peer '%s' in case '%s'\n", peer_name.c_str(), case_name.c_str());
  return 2;
}

}  // namespace stacom::bench
