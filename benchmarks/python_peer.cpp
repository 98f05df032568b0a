// benchmarks/python_peer.cpp — runs a Python peer script in a child process and reads its report
// (protocol in python_peer.h).
#include "benchmarks/python_peer.h"

#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "benchmarks/runner.h"
#include "weights_format/npy.h"

#ifndef STACOM_BENCH_DIR
#error "STACOM_BENCH_DIR (the benchmarks/ source folder) must be defined by the build"
#endif

namespace stacom::bench {

namespace {

namespace fs = std::filesystem;

// A fresh folder "<parent>/<tag>-XXXXXX" (mkdtemp); parent is created if needed.
std::string fresh_folder(const std::string& parent, const std::string& tag) {
  fs::create_directories(parent);
  std::string pattern = (fs::path(parent) / (tag + "-XXXXXX")).string();
  if (!mkdtemp(pattern.data())) throw std::runtime_error("cannot create a folder under " + parent);
  return pattern;
}

Stats run_python_peer(const PythonPeer& spec, const Context& ctx, const Options& options, std::string* kernel) {
  const std::string script = (fs::path(STACOM_BENCH_DIR) / spec.script).string();
  if (access(kPeerPython, X_OK) != 0) throw PeerSkipped(std::string(kPeerPython) + " is not there");
  if (!fs::exists(script)) throw std::runtime_error("peer " + spec.name + ": " + script + " is missing");

  const std::string scratch = ctx.scratch_dir.empty() ? fs::temp_directory_path().string() : ctx.scratch_dir;
  const std::string inputs = fresh_folder(scratch, spec.name);
  // The inputs folder goes when this run of the peer ends, also when it throws.
  struct RemoveOnExit {
    std::string path;
    ~RemoveOnExit() {
      std::error_code ignored;
      fs::remove_all(path, ignored);
    }
  } remove_inputs{inputs};
  const std::string cache = (fs::path(scratch) / "cache").string();
  fs::create_directories(cache);
  if (spec.write_inputs) spec.write_inputs(inputs);
  std::vector<std::string> argv = {kPeerPython, script};
  argv.insert(argv.end(), spec.args.begin(), spec.args.end());
  const std::vector<std::string> protocol = {"--inputs",   inputs,
                                             "--cache",    cache,
                                             "--threads",  std::to_string(ctx.threads),
                                             "--min-reps", std::to_string(options.min_reps),
                                             "--max-reps", std::to_string(options.max_reps),
                                             "--min-time", std::to_string(options.min_time_s),
                                             "--warmup",   std::to_string(options.warmup_s)};
  argv.insert(argv.end(), protocol.begin(), protocol.end());
  const ChildResult child = run_child(argv, {"OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"},
                                      {"OPENBLAS_NUM_THREADS=" + std::to_string(ctx.threads)});
  if (child.exit_code != 0)
    throw std::runtime_error("peer " + spec.name + ": " + spec.script + " exited with " +
                             (child.exit_code < 0 ? std::string("a signal") : std::to_string(child.exit_code)) +
                             " (its messages are above)");
  return parse_peer_report(child.out, "peer " + spec.name, kernel);
}

}  // namespace

Peer python_peer(PythonPeer spec) {
  Peer p;
  p.name = spec.name;
  p.self_timed = [spec](const Context& ctx, const Options& options, std::string* kernel) {
    return run_python_peer(spec, ctx, options, kernel);
  };
  return p;
}

void write_peer_inputs(const std::string& dir, const std::map<std::string, const Tensor*>& arrays) {
  std::map<std::string, wf::NpyArray> npz;
  for (const auto& [name, tensor] : arrays) npz[name] = wf::NpyArray::from_tensor(*tensor);
  wf::write_npz((fs::path(dir) / "inputs.npz").string(), npz);
}

}  // namespace stacom::bench
