// tests/fuzz/fuzz_replay.cpp — deterministic replay of the fuzz entry point (a ctest, with gcc or
// clang, under ASan+UBSan in CI): every file of the seed corpus, then N mutations of each made by a
// seeded generator — bit flips, truncations, inserted and deleted bytes, "interesting" integers
// written over bytes, and format-aware edits (.npy header digits and descr; zip size/offset fields).
//
//   fuzz_replay CORPUS_DIR [MUTATIONS_PER_FILE] [SEED]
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

#include "tests/fuzz/fuzz_weights.h"

namespace {

// splitmix64 as a tiny deterministic generator (the same mixer as the test-weight generator).
struct Rng {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  size_t below(size_t n) { return n ? size_t(next() % n) : 0; }
};

const uint32_t kInteresting[] = {0, 1, 0x7F, 0x80, 0xFF, 0x7FFF, 0x8000, 0xFFFF, 0x7FFFFFFF, 0x80000000u, 0xFFFFFFFFu, 64, 1000};

void write_le(std::vector<uint8_t>& b, size_t at, uint32_t v, int bytes) {
  for (int k = 0; k < bytes && at + k < b.size(); ++k) b[at + k] = uint8_t(v >> (8 * k));
}

std::vector<uint8_t> mutate(const std::vector<uint8_t>& seed, Rng& rng) {
  std::vector<uint8_t> b = seed;
  const int rounds = 1 + int(rng.below(3));
  for (int r = 0; r < rounds; ++r) {
    switch (rng.below(8)) {
      case 0:  // flip 1-4 bits
        for (int k = 1 + int(rng.below(4)); k > 0 && !b.empty(); --k) b[rng.below(b.size())] ^= uint8_t(1u << rng.below(8));
        break;
      case 1:  // truncate
        b.resize(rng.below(b.size() + 1));
        break;
      case 2: {  // insert random bytes
        const size_t at = rng.below(b.size() + 1);
        std::vector<uint8_t> ins(1 + rng.below(16));
        for (uint8_t& x : ins) x = uint8_t(rng.next());
        b.insert(b.begin() + ptrdiff_t(at), ins.begin(), ins.end());
        break;
      }
      case 3: {  // delete a range
        if (b.empty()) break;
        const size_t at = rng.below(b.size());
        const size_t n = std::min(b.size() - at, 1 + rng.below(32));
        b.erase(b.begin() + ptrdiff_t(at), b.begin() + ptrdiff_t(at + n));
        break;
      }
      case 4:  // an interesting integer over 1, 2 or 4 bytes
        if (!b.empty()) write_le(b, rng.below(b.size()), kInteresting[rng.below(std::size(kInteresting))], 1 << rng.below(3));
        break;
      case 5: {  // .npy header edit: change a digit, a descr letter or a quote inside the first 128 bytes
        const size_t limit = std::min<size_t>(b.size(), 128);
        std::vector<size_t> spots;
        for (size_t i = 8; i < limit; ++i)
          if ((b[i] >= '0' && b[i] <= '9') || b[i] == '<' || b[i] == '\'' || b[i] == ',' || b[i] == 'f' || b[i] == '(') spots.push_back(i);
        if (spots.empty()) break;
        const char repl[] = "0123456789>|=<'\",()fiubOT ";
        b[spots[rng.below(spots.size())]] = uint8_t(repl[rng.below(sizeof(repl) - 1)]);
        break;
      }
      case 6: {  // zip field edit: a size/offset/count field right after a "PK" signature
        std::vector<size_t> sigs;
        for (size_t i = 0; i + 4 <= b.size(); ++i)
          if (b[i] == 'P' && b[i + 1] == 'K' && b[i + 2] <= 8) sigs.push_back(i);
        if (sigs.empty()) break;
        const size_t at = sigs[rng.below(sigs.size())] + 4 + 2 * rng.below(22);
        write_le(b, at, kInteresting[rng.below(std::size(kInteresting))], rng.below(2) ? 4 : 2);
        break;
      }
      default: {  // duplicate a chunk (repeated records, overlapping data)
        if (b.size() < 2) break;
        const size_t from = rng.below(b.size());
        const size_t n = std::min(b.size() - from, 1 + rng.below(64));
        const std::vector<uint8_t> chunk(b.begin() + ptrdiff_t(from), b.begin() + ptrdiff_t(from + n));
        b.insert(b.begin() + ptrdiff_t(rng.below(b.size() + 1)), chunk.begin(), chunk.end());
        break;
      }
    }
  }
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: fuzz_replay CORPUS_DIR [MUTATIONS_PER_FILE] [SEED]\n");
    return 2;
  }
  const int per_file = argc > 2 ? std::atoi(argv[2]) : 500;
  const uint64_t seed = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 1;
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(argv[1], ec))
    if (e.is_regular_file()) files.push_back(e.path());
  if (ec || files.empty()) {
    std::fprintf(stderr, "fuzz_replay: no corpus files in %s\n", argv[1]);
    return 2;
  }
  std::sort(files.begin(), files.end());  // a fixed order: the same mutations on every run
  const auto start = std::chrono::steady_clock::now();
  long runs = 0, npy_ok = 0, npz_ok = 0, entries = 0, manifests = 0;
  auto run = [&](const std::vector<uint8_t>& bytes) {
    const stacom::fuzz::Outcome o = stacom::fuzz::run_weights_input(bytes.data(), bytes.size());
    ++runs;
    npy_ok += o.npy_ok;
    npz_ok += o.npz_ok;
    entries += o.npz_entries_read;
    manifests += o.manifest_ok;
  };
  for (size_t f = 0; f < files.size(); ++f) {
    std::ifstream in(files[f], std::ios::binary);
    const std::vector<uint8_t> original((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    run(original);
    Rng rng{seed * 0x9E3779B97F4A7C15ull + f};
    for (int m = 0; m < per_file; ++m) run(mutate(original, rng));
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("fuzz_replay: %zu corpus files, %ld inputs in %.2f s: %ld parsed as .npy, %ld as .npz (%ld members read), "
              "%ld manifests; no crash\n",
              files.size(), runs, secs, npy_ok, npz_ok, entries, manifests);
  return 0;
}
