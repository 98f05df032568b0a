// benchmarks/harness.cpp — case registry, the timing loop, peak-RSS measurement, child processes and the peers
// run in them.
#include "benchmarks/harness.h"

#include <malloc.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include <omp.h>
#include <nlohmann/json.hpp>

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

Options options_for(const Case& c, Options options) {
  if (c.max_reps > 0) {
    options.max_reps = std::min(options.max_reps, c.max_reps);
    options.min_reps = std::min(options.min_reps, options.max_reps);
  }
  return options;
}

namespace {

// A "Key:   123 kB" line of /proc/self/status in MiB, or −1.
double proc_status_mb(const char* key) {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return -1;
  char line[256];
  double mb = -1;
  const size_t key_len = std::strlen(key);
  while (std::fgets(line, sizeof line, f)) {
    if (std::strncmp(line, key, key_len) == 0 && line[key_len] == ':') {
      mb = std::strtod(line + key_len + 1, nullptr) / 1024.0;
      break;
    }
  }
  std::fclose(f);
  return mb;
}

}  // namespace

double reset_peak_rss() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
  // "5" resets the peak resident set size to the current one (Linux ≥ 4.0, proc(5)).
  std::FILE* f = std::fopen("/proc/self/clear_refs", "w");
  if (!f) return -1;
  const bool ok = std::fputs("5", f) >= 0;
  if (std::fclose(f) != 0 || !ok) return -1;
  return proc_status_mb("VmRSS");
}

double peak_rss_mb() { return proc_status_mb("VmHWM"); }

ChildResult run_child(const std::vector<std::string>& args, const std::vector<std::string>& unset_env,
                      const std::vector<std::string>& set_env) {
  if (args.empty()) throw std::invalid_argument("run_child: empty argv");
  std::vector<std::string> argv_storage = args;
  std::vector<char*> argv;
  for (std::string& a : argv_storage) argv.push_back(a.data());
  argv.push_back(nullptr);

  // The environment minus unset_env and minus the keys set_env replaces, then set_env.
  const auto key_of = [](const std::string& entry) { return entry.substr(0, entry.find('=')); };
  std::vector<std::string> env_storage;
  for (char** e = environ; *e; ++e) {
    const std::string key = key_of(*e);
    const bool unset = std::find(unset_env.begin(), unset_env.end(), key) != unset_env.end();
    const bool replaced =
        std::any_of(set_env.begin(), set_env.end(), [&](const std::string& s) { return key_of(s) == key; });
    if (!unset && !replaced) env_storage.push_back(*e);
  }
  env_storage.insert(env_storage.end(), set_env.begin(), set_env.end());
  std::vector<char*> envp;
  for (std::string& e : env_storage) envp.push_back(e.data());
  envp.push_back(nullptr);

  int out_pipe[2];
  if (pipe(out_pipe) != 0) throw std::runtime_error(args[0] + ": pipe() failed");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, out_pipe[0]);
  posix_spawn_file_actions_addclose(&actions, out_pipe[1]);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0].c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  close(out_pipe[1]);
  if (rc != 0) {
    close(out_pipe[0]);
    throw std::runtime_error(args[0] + ": cannot start child process: " + std::strerror(rc));
  }
  ChildResult result;
  char buffer[4096];
  for (ssize_t got; (got = read(out_pipe[0], buffer, sizeof buffer)) > 0;) result.out.append(buffer, size_t(got));
  close(out_pipe[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

Stats parse_peer_report(const std::string& output, const std::string& who, std::string* kernel) {
  // The last non-empty line: a script may print other things before its report.
  size_t end = output.find_last_not_of(" \t\r\n");
  const size_t begin = end == std::string::npos ? 0 : output.rfind('\n', end);
  const std::string line =
      end == std::string::npos ? std::string() : output.substr(begin == std::string::npos ? 0 : begin + 1);
  const nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_object() && j.contains("skipped"))
    throw PeerSkipped(j["skipped"].is_string() ? j["skipped"].get<std::string>() : j["skipped"].dump());
  if (!j.is_object() || !j.contains("median_s") || !j["median_s"].is_number())
    throw std::runtime_error(who + ": unexpected output: " + output);
  Stats s;
  s.reps = j.value("reps", 0);
  s.median_s = j.value("median_s", 0.0);
  s.min_s = j.value("min_s", 0.0);
  s.max_s = j.value("max_s", 0.0);
  s.peak_rss_mb = j.value("peak_rss_mb", -1.0);
  s.base_rss_mb = j.value("base_rss_mb", -1.0);
  if (kernel) *kernel = j.value("kernel", std::string());
  return s;
}

Stats run_peer_in_child(const std::string& case_name, const Peer& peer, int threads, const Options& options,
                        std::string* kernel) {
  // This executable in the hidden --peer-run mode.
  const std::vector<std::string> args = {"/proc/self/exe",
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
  const ChildResult child = run_child(args, peer.unset_env);
  if (child.exit_code != 0)
    throw std::runtime_error("peer " + peer.name + " of " + case_name + ": child process failed");
  return parse_peer_report(child.out, "peer " + peer.name, kernel);
}

int peer_run_main(const std::string& case_name, const std::string& peer_name, int threads, const Options& options) {
  for (const Case& c : registered_cases()) {
    if (c.name != case_name) continue;
    for (const Peer& p : c.peers) {
      if (p.name != peer_name) continue;
      omp_set_num_threads(threads);
      Context ctx;
      ctx.threads = threads;
      const double base_mb = reset_peak_rss();
      Stats s = time_work(p.setup(ctx), options_for(c, options));
      s.peak_rss_mb = peak_rss_mb();
      s.base_rss_mb = base_mb;
      nlohmann::json j;
      j["reps"] = s.reps;
      j["median_s"] = s.median_s;
      j["min_s"] = s.min_s;
      j["max_s"] = s.max_s;
      j["peak_rss_mb"] = s.peak_rss_mb;
      j["base_rss_mb"] = s.base_rss_mb;
      j["kernel"] = p.kernel ? p.kernel() : std::string();
      std::printf("%s\n", j.dump().c_str());
      return 0;
    }
  }
  std::fprintf(stderr, "stacom-bench: --peer-run: no peer '%s' in case '%s'\n", peer_name.c_str(), case_name.c_str());
  return 2;
}

}  // namespace stacom::bench
