// kernels/cpu.cpp — CPU feature detection (cpuid + xgetbv) and the STACOM_ISA override.
// Bit positions from the Intel SDM vol. 2A (CPUID) and vol. 1 §13 (XCR0); AMD uses the same bits.
#include "kernels/cpu.h"

#include <cpuid.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace stacom {

namespace {

struct CpuidRegs {
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
};

CpuidRegs cpuid(unsigned leaf, unsigned subleaf) {
  CpuidRegs r;
  // __get_cpuid_count checks the maximum supported leaf first and leaves the registers zero beyond it.
  if (!__get_cpuid_count(leaf, subleaf, &r.eax, &r.ebx, &r.ecx, &r.edx)) r = CpuidRegs{};
  return r;
}

// XCR0 through xgetbv; only valid when cpuid says OSXSAVE (otherwise the instruction faults).
uint64_t read_xcr0() {
  unsigned lo = 0, hi = 0;
  __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
  return (uint64_t(hi) << 32) | lo;
}

bool bit(unsigned reg, int b) { return (reg >> b) & 1u; }

CpuFeatures detect() {
  CpuFeatures f;
  const CpuidRegs leaf0 = cpuid(0, 0);
  char vendor[13] = {};
  std::memcpy(vendor + 0, &leaf0.ebx, 4);
  std::memcpy(vendor + 4, &leaf0.edx, 4);
  std::memcpy(vendor + 8, &leaf0.ecx, 4);
  f.vendor = vendor;

  const CpuidRegs ext0 = cpuid(0x80000000u, 0);
  if (ext0.eax >= 0x80000004u) {
    char brand[49] = {};
    for (unsigned i = 0; i < 3; ++i) {
      const CpuidRegs r = cpuid(0x80000002u + i, 0);
      std::memcpy(brand + 16 * i + 0, &r.eax, 4);
      std::memcpy(brand + 16 * i + 4, &r.ebx, 4);
      std::memcpy(brand + 16 * i + 8, &r.ecx, 4);
      std::memcpy(brand + 16 * i + 12, &r.edx, 4);
    }
    f.brand = brand;
    while (!f.brand.empty() && f.brand.back() == ' ') f.brand.pop_back();
    while (!f.brand.empty() && f.brand.front() == ' ') f.brand.erase(f.brand.begin());
  }

  const CpuidRegs leaf1 = cpuid(1, 0);
  f.fma = bit(leaf1.ecx, 12);
  const bool osxsave = bit(leaf1.ecx, 27);
  f.avx = bit(leaf1.ecx, 28);
  f.f16c = bit(leaf1.ecx, 29);
  if (osxsave) {
    const uint64_t xcr0 = read_xcr0();
    f.os_saves_ymm = (xcr0 & 0x6) == 0x6;    // SSE (bit 1) and AVX (bit 2) state
    f.os_saves_zmm = (xcr0 & 0xE6) == 0xE6;  // plus opmask (5), ZMM_Hi256 (6), Hi16_ZMM (7)
  }
  if (leaf0.eax >= 7) {
    const CpuidRegs leaf7 = cpuid(7, 0);
    f.avx2 = bit(leaf7.ebx, 5);
    f.avx512f = bit(leaf7.ebx, 16);
    f.avx512dq = bit(leaf7.ebx, 17);
    f.avx512bw = bit(leaf7.ebx, 30);
    f.avx512vl = bit(leaf7.ebx, 31);
  }
  return f;
}

}  // namespace

const CpuFeatures& cpu_features() {
  static const CpuFeatures features = detect();  // initialised once (thread-safe), never written again
  return features;
}

bool isa_supported(Isa isa, const CpuFeatures& f) {
  const bool avx2 = f.avx && f.avx2 && f.fma && f.f16c && f.os_saves_ymm;
  switch (isa) {
    case Isa::Generic:
      return true;
    case Isa::Avx2:
      return avx2;
    case Isa::Avx512:
      return avx2 && f.avx512f && f.avx512bw && f.avx512dq && f.avx512vl && f.os_saves_zmm;
  }
  return false;
}

bool isa_supported(Isa isa) { return isa_supported(isa, cpu_features()); }

Isa best_supported_isa(const CpuFeatures& f) {
  if (isa_supported(Isa::Avx512, f)) return Isa::Avx512;
  if (isa_supported(Isa::Avx2, f)) return Isa::Avx2;
  return Isa::Generic;
}

const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::Generic:
      return "generic";
    case Isa::Avx2:
      return "avx2";
    case Isa::Avx512:
      return "avx512";
  }
  return "unknown";
}

std::optional<Isa> parse_isa(std::string_view name) {
  for (Isa isa : {Isa::Generic, Isa::Avx2, Isa::Avx512})
    if (name == isa_name(isa)) return isa;
  return std::nullopt;
}

Isa resolve_isa(const char* env_value, const CpuFeatures& features, std::string* warning) {
  const Isa best = best_supported_isa(features);
  if (env_value == nullptr || *env_value == '\0') return best;
  const std::optional<Isa> asked = parse_isa(env_value);
  if (!asked) {
    if (warning)
      *warning = std::string("STACOM_ISA=") + env_value + " is not one of generic|avx2|avx512; using " + isa_name(best);
    return best;
  }
  if (!isa_supported(*asked, features)) {
    if (warning)
      *warning = std::string("STACOM_ISA=") + env_value + " is not supported by this CPU; using " + isa_name(best);
    return best;
  }
  return *asked;
}

Isa active_isa() {
  static const Isa isa = [] {
    std::string warning;
    const Isa chosen = resolve_isa(std::getenv("STACOM_ISA"), cpu_features(), &warning);
    if (!warning.empty()) std::fprintf(stderr, "stacom: warning: %s\n", warning.c_str());
    return chosen;
  }();
  return isa;
}

}  // namespace stacom
