// benchmarks/python_peer.h — a peer that is a Python script (PyTorch eager, benchmarks/peers/*.py) run by
// /usr/bin/python3 in a child process.
//
// Protocol (benchmarks/peers/peer_common.py implements the script side):
//   /usr/bin/python3 benchmarks/<script> <args...> --inputs DIR --threads N --min-reps R --max-reps M
//                    --min-time S --warmup W [--cache DIR]
// DIR holds what write_inputs wrote (the case's exact inputs, so both sides run the same numbers). The script
// sets up, warms up and times repetitions with the loop of time_work, then prints one JSON line
// {reps, median_s, min_s, max_s, kernel, peak_rss_mb, base_rss_mb}, or {"skipped": "<why>"} when it cannot run
// (no torch): the peer then throws PeerSkipped and stacom-bench reports the case without it.
//
// The child's environment lacks OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE (so torch's OpenBLAS picks its best
// kernel: a peer runs at its best) and has OPENBLAS_NUM_THREADS = N (torch.set_num_threads does not
// reach OpenBLAS's own pool; without it a "1-thread" torch run would do its GEMMs on every core).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "benchmarks/harness.h"
#include "kernels/tensor.h"

namespace stacom::bench {

struct PythonPeer {
  std::string name;               // the peer's name in the report, e.g. "torch", "torch_full_mesh"
  std::string script;             // path relative to benchmarks/, e.g. "peers/torch_sampling.py"
  std::vector<std::string> args;  // fixed arguments before the protocol's, e.g. {"--mode", "step"}
  // Writes the inputs into the (existing, empty) folder given; called once per run of the peer.
  std::function<void(const std::string& dir)> write_inputs;
};

// The interpreter the peers run with (Debian's python3-torch lives there).
constexpr const char* kPeerPython = "/usr/bin/python3";

Peer python_peer(PythonPeer spec);

// Writes `arrays` as float32 into <dir>/inputs.npz (what peer_common.load_inputs reads).
void write_peer_inputs(const std::string& dir, const std::map<std::string, const Tensor*>& arrays);

}  // namespace stacom::bench
