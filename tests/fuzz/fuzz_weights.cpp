// tests/fuzz/fuzz_weights.cpp — fuzz entry point for the weights readers (.npy, .npz, manifest.json).
// The libFuzzer target fuzz_weights calls it from fuzz_main.cpp (-DSTACOM_BUILD_FUZZERS=ON, clang); the
// fuzz_replay_weights ctest (fuzz_replay.cpp) replays the seed corpus and deterministic mutations of it.
#include "tests/fuzz/fuzz_weights.h"

#include <string>
#include <vector>

#include "weights_format/manifest.h"
#include "weights_format/npy.h"

namespace stacom::fuzz {

namespace {

// Small limits: a fuzzer must not be able to ask for gigabytes, and the readers must refuse
// politely when an input claims more than the limits allow.
wf::ReadLimits fuzz_limits() {
  wf::ReadLimits limits;
  limits.max_header_bytes = 1 << 16;
  limits.max_array_bytes = uint64_t(64) << 20;
  return limits;
}

// Touches every element through the conversions, so that a wrong size would be seen by ASan.
void consume(const wf::NpyArray& a) {
  const std::vector<double> v = a.to_float64();
  volatile double sink = 0;
  for (double x : v) sink = sink + x;
  if (a.shape.size() <= 4) (void)a.to_tensor("fuzz", "array");
}

}  // namespace

Outcome run_weights_input(const uint8_t* data, size_t size) {
  Outcome out;
  const wf::ReadLimits limits = fuzz_limits();
  try {
    consume(wf::parse_npy(data, size, "fuzz.npy", limits));
    out.npy_ok = true;
  } catch (const wf::FormatError&) {}
  try {
    const wf::NpzReader r = wf::open_npz_memory(std::vector<uint8_t>(data, data + size), "fuzz.npz", limits);
    out.npz_ok = true;
    for (const std::string& key : r.keys()) {
      try {
        const wf::NpyArray a = r.read(key);
        consume(a);
        ++out.npz_entries_read;
        if (key == wf::kManifestEntry && a.dtype == wf::DType::u8) {
          (void)wf::parse_manifest(std::string(a.bytes.begin(), a.bytes.end()), "fuzz.npz:manifest.json");
          out.manifest_ok = true;
        }
      } catch (const wf::FormatError&) {}
    }
  } catch (const wf::FormatError&) {}
  try {
    (void)wf::parse_manifest(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
    out.manifest_ok = true;
  } catch (const wf::FormatError&) {}
  return out;
}

}  // namespace stacom::fuzz
