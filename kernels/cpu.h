// kernels/cpu.h — which x86-64 instruction sets this CPU (and its operating system) supports, and
// which one the optimised kernels use.
//
// Detection runs once (cpuid for the instruction bits, xgetbv for the register state the OS saves:
// an AVX-512 CPU under an OS that does not save ZMM state must not run AVX-512 code). The kernels
// use active_isa(): the best supported ISA, unless the environment variable STACOM_ISA
// (generic | avx2 | avx512) asks for another one. STACOM_ISA is read once per process; asking for
// an ISA the CPU lacks falls back to the best supported one with a one-line warning on stderr,
// never an illegal-instruction crash.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace stacom {

// Ordered: a higher value implies every lower one.
enum class Isa : uint8_t {
  Generic = 0,  // baseline x86-64 (SSE2), plain C++ loops
  Avx2 = 1,     // AVX2 + FMA (+ F16C)
  Avx512 = 2,   // AVX-512 F, BW, DQ, VL (+ AVX2, FMA)
};

struct CpuFeatures {
  std::string vendor;  // "GenuineIntel", "AuthenticAMD", ...
  std::string brand;   // processor brand string, e.g. "AMD EPYC ..."
  // Instruction bits from cpuid.
  bool fma = false, f16c = false, avx = false, avx2 = false;
  bool avx512f = false, avx512bw = false, avx512dq = false, avx512vl = false;
  // Register state enabled by the OS (XCR0 through xgetbv).
  bool os_saves_ymm = false;  // XCR0 bits 1, 2
  bool os_saves_zmm = false;  // XCR0 bits 5, 6, 7 (opmask, upper ZMM0-15, ZMM16-31)
};

// Detected once on first call; immutable afterwards.
const CpuFeatures& cpu_features();

bool isa_supported(Isa isa, const CpuFeatures& features);
bool isa_supported(Isa isa);  // on this CPU
Isa best_supported_isa(const CpuFeatures& features);

const char* isa_name(Isa isa);                        // "generic", "avx2", "avx512"
std::optional<Isa> parse_isa(std::string_view name);  // the names above, case-sensitive

// What STACOM_ISA = env_value (nullptr when unset) selects on a CPU with these features. A
// warning, when there is one, is written to *warning (unknown name, or an ISA the CPU lacks).
Isa resolve_isa(const char* env_value, const CpuFeatures& features, std::string* warning);

// The ISA the kernels use: resolve_isa(getenv("STACOM_ISA"), cpu_features()), computed once
// (the warning, if any, is printed once to stderr).
Isa active_isa();

}  // namespace stacom
