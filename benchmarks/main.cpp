// benchmarks/main.cpp — `stacom-bench`: runs the registered cases (benchmarks/cases/*.cpp) and their
// peers side by side, as a table or as one JSON object per line per (case, peer).
//
// JSON fields (other tools read them; keep the names): case, threads, reps, rounds, median_s, min_s, max_s,
// gflops, peak_fraction (of the measured per-core FMA peak × threads), peak_gflops (that product),
// kernel; and on lines with a peer: peer, peer_median_s, peer_min_s, peer_max_s, peer_reps, peer_gflops, peer_kernel,
// speedup (peer_median_s / median_s), peer_peak_rss_mb, peer_base_rss_mb. A case without peers gives one line
// without peer fields. peak_rss_mb is the process's resident-set high-water mark over the case's setup, warm-up
// and repetitions (reset just before setup); base_rss_mb what the process held at that reset (MiB; the peer_
// ones the same for the peer's process). A peer that cannot run here (no torch) is left out with one line
// "peer <name> skipped: <why>" on stderr. rounds: how many times ours and the peers were run in turn
// (--rounds); with more than one, medians are the median of the rounds' medians, min/max over all rounds.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <omp.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "benchmarks/harness.h"
#include "benchmarks/runner.h"
#include "kernels/cpu.h"

namespace {

using namespace stacom::bench;

bool matches(const std::string& name, const std::vector<std::string>& patterns) {
  if (patterns.empty()) return true;
  for (const std::string& p : patterns)
    if (name == p || name.rfind(p, 0) == 0) return true;
  return false;
}

struct PeerResult {
  std::string name, kernel, error;
  Stats stats;
};

double gflops_of(double flops, double seconds) { return flops > 0 && seconds > 0 ? flops / seconds * 1e-9 : 0; }

// The run's scratch folder (Context::scratch_dir): made at start, removed with everything in it at exit.
struct ScratchFolder {
  std::string path;
  ScratchFolder() {
    std::string pattern = (std::filesystem::temp_directory_path() / "stacom-bench-XXXXXX").string();
    if (!mkdtemp(pattern.data())) throw std::runtime_error("cannot create a temporary folder");
    path = pattern;
  }
  ~ScratchFolder() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
};

// Our side of a case, its peak memory measured around setup + timing.
Stats run_ours(const Case& c, const Context& ctx, const Options& options) {
  const double base_mb = reset_peak_rss();
  Stats s = time_work(c.setup(ctx), options);
  s.peak_rss_mb = peak_rss_mb();
  s.base_rss_mb = base_mb;
  return s;
}

// One peer: in-process, in a child process (unset_env) or self-timed (a Python script). Throws PeerSkipped.
PeerResult run_peer(const Case& c, const Peer& p, const Context& ctx, const Options& options) {
  PeerResult r;
  r.name = p.name;
  try {
    if (p.self_timed) {
      r.stats = p.self_timed(ctx, options, &r.kernel);
    } else if (!p.unset_env.empty()) {
      r.stats = run_peer_in_child(c.name, p, ctx.threads, options, &r.kernel);
    } else {
      omp_set_num_threads(ctx.threads);
      const double base_mb = reset_peak_rss();
      r.stats = time_work(p.setup(ctx), options);
      r.stats.peak_rss_mb = peak_rss_mb();
      r.stats.base_rss_mb = base_mb;
      r.kernel = p.kernel ? p.kernel() : std::string();
    }
  } catch (const PeerSkipped&) {
    throw;
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  omp_set_num_threads(ctx.threads);
  return r;
}

// Rounds of one side (ours or one peer) as one figure: the median of the rounds' medians, the least
// minimum and the largest maximum, all repetitions counted; peak RSS the largest, base RSS the first.
Stats combine_rounds(const std::vector<Stats>& rounds) {
  Stats s = rounds.front();
  std::vector<double> medians;
  for (const Stats& r : rounds) medians.push_back(r.median_s);
  std::sort(medians.begin(), medians.end());
  const size_t n = medians.size();
  s.median_s = n % 2 ? medians[n / 2] : 0.5 * (medians[n / 2 - 1] + medians[n / 2]);
  s.reps = 0;
  for (const Stats& r : rounds) {
    s.min_s = std::min(s.min_s, r.min_s);
    s.max_s = std::max(s.max_s, r.max_s);
    s.reps += r.reps;
    s.peak_rss_mb = std::max(s.peak_rss_mb, r.peak_rss_mb);
  }
  return s;
}

// A measured figure or null when unknown (negative).
nlohmann::json mb_or_null(double mb) { return mb >= 0 ? nlohmann::json(mb) : nlohmann::json(); }

void print_table_header() {
  std::printf("%-28s %3s %-24s %10s %10s %10s %8s %6s %7s | %-15s %10s %8s %7s %7s  %s\n", "case", "thr", "kernel",
              "median_ms", "min_ms", "max_ms", "GFLOP/s", "%peak", "peak_MB", "peer", "peer_ms", "GFLOP/s", "speedup",
              "peak_MB", "peer_kernel");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"stacom-bench — microbenchmarks of stacom.cpp's kernels and stages, with peers side by side"};
  std::vector<std::string> case_patterns;
  std::vector<int> thread_counts{1};
  bool json = false, list = false, no_peers = false;
  int rounds = 1;
  Options options;
  std::string peer_run_case, peer_run_name;
  app.add_option("--case", case_patterns, "Case name or prefix (repeatable; default: all)");
  app.add_option("--threads", thread_counts, "Thread counts, e.g. --threads 1,2 (default 1)")
      ->delimiter(',')
      ->check(CLI::Range(1, 1024));
  app.add_flag("--json", json, "One JSON object per line per (case, peer)");
  app.add_flag("--list", list, "List the cases and exit");
  app.add_flag("--no-peers", no_peers, "Skip the peers");
  app.add_option("--reps", options.min_reps, "Timed repetitions at least (default 5)")->check(CLI::Range(1, 1000000));
  app.add_option("--min-time", options.min_time_s, "Seconds of timed repetitions at least (default 0.5)")
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--rounds", rounds,
                 "Alternate ours and the peers this many times and report the median of the rounds' medians "
                 "(default 1): on a shared machine whose speed drifts over seconds, both sides then see the "
                 "same mix of fast and slow spells")
      ->check(CLI::Range(1, 100));
  app.add_option("--peer-run", peer_run_case)->group("");  // hidden: child-process mode for a peer
  app.add_option("--peer", peer_run_name)->group("");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  options.max_reps = std::max(options.max_reps, options.min_reps);

  try {
    if (!peer_run_case.empty()) return peer_run_main(peer_run_case, peer_run_name, thread_counts.front(), options);
    const ScratchFolder scratch;

    std::vector<Case> cases;
    for (Case& c : registered_cases())
      if (matches(c.name, case_patterns)) cases.push_back(std::move(c));
    if (cases.empty()) {
      std::fprintf(stderr, "stacom-bench: no case matches the --case pattern(s); see --list\n");
      return 2;
    }
    if (list) {
      for (const Case& c : cases) {
        std::printf("%-28s %s", c.name.c_str(), c.description.c_str());
        if (!c.peers.empty()) {
          std::printf("  [peers:");
          for (const Peer& p : c.peers) std::printf(" %s", p.name.c_str());
          std::printf("]");
        }
        std::printf("\n");
      }
      return 0;
    }

    if (!json) {
      const auto& f = stacom::cpu_features();
      std::printf("cpu: %s; kernels use %s (STACOM_ISA overrides)\n", f.brand.c_str(),
                  stacom::isa_name(stacom::active_isa()));
    }
    // The per-core peak, measured once on one thread; a run with N threads is compared with N × it
    // (measuring N threads at once on a shared machine mostly measures the other processes).
    const PeakResult core_peak = measure_fma_peak(1);
    if (!json)
      std::printf("measured fp32 FMA peak (%s) per core: %.1f GFLOP/s\n", core_peak.isa.c_str(), core_peak.gflops);
    bool header_printed = false;
    for (const int threads : thread_counts) {
      omp_set_num_threads(threads);
      const PeakResult peak{core_peak.gflops * threads, core_peak.isa};
      for (const Case& c : cases) {
        omp_set_num_threads(threads);
        Context ctx;
        ctx.threads = threads;
        ctx.scratch_dir = scratch.path;
        const Options case_options = options_for(c, options);
        // ours, then every peer, `rounds` times over; a peer that is skipped once is left out after.
        std::vector<Stats> our_rounds;
        std::vector<std::vector<PeerResult>> peer_rounds(c.peers.size());
        std::vector<bool> skipped(c.peers.size(), no_peers);
        for (int r = 0; r < rounds; ++r) {
          omp_set_num_threads(threads);
          our_rounds.push_back(run_ours(c, ctx, case_options));
          for (size_t i = 0; i < c.peers.size(); ++i) {
            if (skipped[i]) continue;
            try {
              peer_rounds[i].push_back(run_peer(c, c.peers[i], ctx, case_options));
            } catch (const PeerSkipped& e) {
              std::fprintf(stderr, "peer %s skipped: %s\n", c.peers[i].name.c_str(), e.what());
              skipped[i] = true;
              peer_rounds[i].clear();
              omp_set_num_threads(threads);
            }
          }
        }
        const Stats ours = combine_rounds(our_rounds);
        const std::string kernel = c.kernel ? c.kernel() : std::string();
        const double flops = c.flops_per_thread ? c.flops * threads : c.flops;
        const double gflops = gflops_of(flops, ours.median_s);
        const double peak_fraction = peak.gflops > 0 ? gflops / peak.gflops : 0;

        std::vector<PeerResult> peers;
        for (const std::vector<PeerResult>& pr : peer_rounds) {
          if (pr.empty()) continue;
          PeerResult merged = pr.front();
          std::vector<Stats> st;
          for (const PeerResult& r : pr) {
            if (!r.error.empty()) merged.error = r.error;
            st.push_back(r.stats);
          }
          if (merged.error.empty()) merged.stats = combine_rounds(st);
          peers.push_back(merged);
        }

        const auto base_json = [&] {
          nlohmann::json j;
          j["case"] = c.name;
          j["threads"] = threads;
          j["reps"] = ours.reps;
          j["rounds"] = rounds;
          j["median_s"] = ours.median_s;
          j["min_s"] = ours.min_s;
          j["max_s"] = ours.max_s;
          j["gflops"] = gflops;
          j["peak_fraction"] = peak_fraction;
          j["peak_gflops"] = peak.gflops;
          j["kernel"] = kernel;
          j["peak_rss_mb"] = mb_or_null(ours.peak_rss_mb);
          j["base_rss_mb"] = mb_or_null(ours.base_rss_mb);
          return j;
        };
        if (json) {
          bool any_peer = false;
          for (const PeerResult& r : peers) {
            nlohmann::json j = base_json();
            j["peer"] = r.name;
            if (!r.error.empty()) {
              j["peer_error"] = r.error;
            } else {
              j["peer_median_s"] = r.stats.median_s;
              j["peer_min_s"] = r.stats.min_s;
              j["peer_max_s"] = r.stats.max_s;
              j["peer_reps"] = r.stats.reps;
              j["peer_gflops"] = gflops_of(flops, r.stats.median_s);
              j["peer_kernel"] = r.kernel;
              j["speedup"] = ours.median_s > 0 ? r.stats.median_s / ours.median_s : 0;
              j["peer_peak_rss_mb"] = mb_or_null(r.stats.peak_rss_mb);
              j["peer_base_rss_mb"] = mb_or_null(r.stats.base_rss_mb);
            }
            std::printf("%s\n", j.dump().c_str());
            any_peer = true;
          }
          if (!any_peer) std::printf("%s\n", base_json().dump().c_str());
        } else {
          if (!header_printed) print_table_header();
          header_printed = true;
          const auto print_row = [&](const PeerResult* r) {
            std::printf("%-28s %3d %-24s %10.3f %10.3f %10.3f %8.1f %5.1f%% %7.0f", c.name.c_str(), threads,
                        kernel.c_str(), ours.median_s * 1e3, ours.min_s * 1e3, ours.max_s * 1e3, gflops,
                        100 * peak_fraction, ours.peak_rss_mb);
            if (r == nullptr) {
              std::printf(" |\n");
            } else if (!r->error.empty()) {
              std::printf(" | %-15s error: %s\n", r->name.c_str(), r->error.c_str());
            } else {
              std::printf(" | %-15s %10.3f %8.1f %6.2fx %7.0f  %s\n", r->name.c_str(), r->stats.median_s * 1e3,
                          gflops_of(flops, r->stats.median_s), r->stats.median_s / ours.median_s, r->stats.peak_rss_mb,
                          r->kernel.c_str());
            }
          };
          if (peers.empty()) print_row(nullptr);
          for (const PeerResult& r : peers) print_row(&r);
        }
        std::fflush(stdout);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stacom-bench: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
