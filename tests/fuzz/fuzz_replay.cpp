// tests/fuzz/fuzz_replay.cpp — deterministic replay of a fuzz entry point (one ctest per target, with gcc or
// clang, under ASan+UBSan in CI): every file of the target's seed corpus, then N mutations of each made by a
// seeded generator — bit flips, truncations, inserted and deleted bytes, "interesting" integers written over
// bytes, and the edits of fuzz_mutate.h that know the format.
//
//   fuzz_replay TARGET CORPUS_DIR [MUTATIONS_PER_FILE] [SEED]
//   TARGET: weights obj gltf glb trajectory contacts affordance body
// With STACOM_FUZZ_REPLAY_LAST=PATH each input is written to PATH before it runs, so that after a crash PATH
// holds the input that caused it (to reproduce it with the libFuzzer binary, or to add it to the corpus).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "tests/fuzz/fuzz_mutate.h"
#include "tests/fuzz/fuzz_targets.h"
#include "tests/fuzz/fuzz_weights.h"

namespace {

using stacom::fuzz::Bytes;
using stacom::fuzz::Format;

int run_weights(const uint8_t* data, size_t size) {
  const stacom::fuzz::Outcome o = stacom::fuzz::run_weights_input(data, size);
  return o.npy_ok || o.npz_ok || o.manifest_ok;
}

struct Target {
  const char* name;
  Format format;
  int (*run)(const uint8_t*, size_t);
};

const Target kTargets[] = {
    {"weights", Format::weights, run_weights},
    {"obj", Format::obj, stacom::fuzz::run_obj_input},
    {"gltf", Format::gltf, stacom::fuzz::run_gltf_input},
    {"glb", Format::glb, stacom::fuzz::run_glb_input},
    {"trajectory", Format::npz, stacom::fuzz::run_trajectory_input},
    {"contacts", Format::npz, stacom::fuzz::run_contacts_input},
    {"affordance", Format::npz, stacom::fuzz::run_affordance_input},
    {"body", Format::npz, stacom::fuzz::run_body_input},
};

}  // namespace

int main(int argc, char** argv) {
  const Target* target = nullptr;
  if (argc >= 3)
    for (const Target& t : kTargets)
      if (std::strcmp(argv[1], t.name) == 0) target = &t;
  if (!target) {
    std::fprintf(stderr, "usage: fuzz_replay TARGET CORPUS_DIR [MUTATIONS_PER_FILE] [SEED]\n  TARGET:");
    for (const Target& t : kTargets) std::fprintf(stderr, " %s", t.name);
    std::fprintf(stderr, "\n");
    return 2;
  }
  const int per_file = argc > 3 ? std::atoi(argv[3]) : 500;
  const uint64_t seed = argc > 4 ? std::strtoull(argv[4], nullptr, 10) : 1;
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(argv[2], ec))
    if (e.is_regular_file()) files.push_back(e.path());
  if (ec || files.empty()) {
    std::fprintf(stderr, "fuzz_replay: no corpus files in %s\n", argv[2]);
    return 2;
  }
  std::sort(files.begin(), files.end());  // a fixed order: the same mutations on every run
  const auto start = std::chrono::steady_clock::now();
  long runs = 0, accepted = 0, seeds_accepted = 0;
  double slowest = 0;  // seconds, of one input
  std::string slowest_input;
  const char* last_path = std::getenv("STACOM_FUZZ_REPLAY_LAST");
  // Runs one input, keeping the slowest (a reader that takes long on a small input is a finding too).
  auto run = [&](const Bytes& bytes, const std::string& label) {
    if (last_path) {  // a new file each time: ext4 flushes a truncated and rewritten one when it is closed
      std::remove(last_path);
      std::ofstream(last_path, std::ios::binary)
          .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    }
    const auto t0 = std::chrono::steady_clock::now();
    const int ok = target->run(bytes.data(), bytes.size());
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t > slowest) slowest = t, slowest_input = label;
    ++runs;
    accepted += ok;
    return ok;
  };
  for (size_t f = 0; f < files.size(); ++f) {
    std::ifstream in(files[f], std::ios::binary);
    const Bytes original((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    seeds_accepted += run(original, files[f].filename().string());
    stacom::fuzz::Rng rng{seed * 0x9E3779B97F4A7C15ull + f};
    for (int m = 0; m < per_file; ++m)
      run(stacom::fuzz::mutate(original, rng, target->format),
          files[f].filename().string() + " mutation " + std::to_string(m));
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "fuzz_replay %s: %zu corpus files (%ld accepted), %ld inputs in %.2f s, %ld accepted, slowest %.1f ms (%s); "
      "no crash\n",
      target->name, files.size(), seeds_accepted, runs, secs, accepted, slowest * 1e3, slowest_input.c_str());
  return 0;
}
