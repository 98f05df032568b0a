// tests/fuzz/fuzz_mutate.h — the format-aware mutations shared by the deterministic replay (fuzz_replay.cpp)
// and the libFuzzer binaries' custom mutator (fuzz_main.cpp): edits that a blind byte mutator rarely makes
// well-formed enough to get past the first checks — a zip member edited and the archive's CRC-32 and sizes
// made right again, .npy header digits and values (NaN, huge, out-of-range integers), OBJ numbers and
// indices, glTF JSON numbers, component and accessor types, data URIs, GLB chunk fields.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace stacom::fuzz {

using Bytes = std::vector<uint8_t>;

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
  template <class T, size_t N>
  const T& pick(const T (&items)[N]) {
    return items[below(N)];
  }
};

enum class Format {
  weights,  // .npy / .npz / manifest.json: the weights replay's original mix of byte, header and zip edits
  npz,      // .npy or .npz arrays: those, plus edits of a member's contents inside a re-packed archive
  obj,
  gltf,
  glb,
};

// A blind byte mutator that edits in place and returns the new size (libFuzzer's LLVMFuzzerMutate in the
// fuzzers); null: the replay's own byte edits.
using BlindMutator = size_t (*)(uint8_t* data, size_t size, size_t max_size);

// One to three edits of `seed`, as the replay makes them.
Bytes mutate(const Bytes& seed, Rng& rng, Format format);
// One edit that knows the format; `blind` (may be null) edits the bytes of an archive member.
void format_edit(Bytes& b, Rng& rng, Format format, BlindMutator blind);

}  // namespace stacom::fuzz
