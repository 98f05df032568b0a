// tests/fuzz/fuzz_weights.h — the one fuzz entry point shared by the libFuzzer target and the
// deterministic replay test: feeds bytes to the .npy parser, the .npz reader (every key read) and the
// manifest parser. Only FormatError is an expected outcome; anything else escapes (a crash to report).
#pragma once

#include <cstddef>
#include <cstdint>

namespace stacom::fuzz {

struct Outcome {
  bool npy_ok = false;       // parse_npy accepted the bytes
  bool npz_ok = false;       // the archive's directory parsed
  int npz_entries_read = 0;  // members that parsed as .npy
  bool manifest_ok = false;  // parse_manifest accepted the bytes (or the archive's manifest entry)
};

Outcome run_weights_input(const uint8_t* data, size_t size);

}  // namespace stacom::fuzz
