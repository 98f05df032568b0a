// tests/fuzz/fuzz_main.cpp — the libFuzzer entry of every target (fuzz_targets.h, fuzz_weights.h). The build
// names the entry point and the input's format (tests/fuzz/CMakeLists.txt): -DSTACOM_FUZZ_ENTRY=run_<target>_input
// -DSTACOM_FUZZ_FORMAT=<fuzz_mutate.h Format>. The custom mutator makes half of the mutations libFuzzer's own
// and half the format-aware edits of fuzz_mutate.h (a zip member edited with libFuzzer's mutator and the
// archive re-packed with right CRC-32s, which a blind mutator would almost never get past).
#include <cstring>

#include "tests/fuzz/fuzz_mutate.h"
#include "tests/fuzz/fuzz_targets.h"
#include "tests/fuzz/fuzz_weights.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)stacom::fuzz::STACOM_FUZZ_ENTRY(data, size);
  return 0;
}

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  stacom::fuzz::Rng rng{seed};
  if (rng.below(2) == 0) return LLVMFuzzerMutate(data, size, max_size);
  stacom::fuzz::Bytes b(data, data + size);
  stacom::fuzz::format_edit(b, rng, stacom::fuzz::Format::STACOM_FUZZ_FORMAT, LLVMFuzzerMutate);
  if (b.size() > max_size) return LLVMFuzzerMutate(data, size, max_size);
  std::memcpy(data, b.data(), b.size());
  return b.size();
}
